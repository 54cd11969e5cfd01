#pragma once
// The one-at-a-time single-ray loop of BvhScene<W>'s batch queries, compiled in its own translation unit
// (ray_single_kernels.cpp): its speed depends on GCC inlining the whole traversal step into it, which it does less
// reliably inside the much larger file that also instantiates the packet kernels (ray_kernels.cpp). The
// interleaved loop stays there (measured: 3-6% slower on overlap random rays when moved).
#include <cstddef>
#include <cstdint>
#include <span>

#include "bvh/bvh_scene.hpp"

namespace mq::detail {

/// Closest hits of rays[begin, end) with the one-at-a-time single-ray batch loop (ray_batch1.hpp) into
/// hits[begin, end). Rays the loop does not take are answered by scene.intersect(ray).
template <int W>
void intersect_single_rays(const BvhScene<W>& scene, std::span<const Ray> rays, std::span<Hit> hits,
                           std::size_t begin, std::size_t end);

/// Occlusion of rays[begin, end) (1 = occluded) into out[begin, end); as intersect_single_rays.
template <int W>
void occluded_single_rays(const BvhScene<W>& scene, std::span<const Ray> rays, std::span<std::uint8_t> out,
                          std::size_t begin, std::size_t end);

}  // namespace mq::detail
