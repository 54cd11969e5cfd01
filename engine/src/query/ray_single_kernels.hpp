#pragma once
// The single-ray side of BvhScene<W>'s batch queries, compiled in its own translation unit
// (ray_single_kernels.cpp): the traversal loops' speed depends on GCC inlining the whole step into them, which it
// does less reliably inside the much larger file that also instantiates the packet kernels (ray_kernels.cpp).
#include <cstddef>
#include <cstdint>
#include <span>

#include "bvh/bvh_scene.hpp"

namespace mq::detail {

/// Whether most 16-ray groups of a sample of `rays` share an origin and nearly a direction (ray_kernels.cpp; also
/// declared, for the packet kernels, in ray_packet.hpp).
bool batch_looks_coherent(std::span<const Ray> rays);

/// Whether a single-ray batch over `rays` runs interleaved (several rays in flight, ray_interleaved.hpp) rather
/// than one ray at a time (ray_batch1.hpp): trees well beyond the L2 cache, incoherent rays.
template <int W>
bool single_rays_interleave(const BvhArrays<W>& bvh, std::span<const Ray> rays);

/// Closest hits of rays[begin, end) with the single-ray batch kernels into hits[begin, end); `interleaved` as
/// single_rays_interleave returned for the whole batch. Rays the fast loops do not take are answered by
/// scene.intersect(ray).
template <int W>
void intersect_single_rays(const BvhScene<W>& scene, std::span<const Ray> rays, std::span<Hit> hits,
                           std::size_t begin, std::size_t end, bool interleaved);

/// Occlusion of rays[begin, end) (1 = occluded) into out[begin, end); as intersect_single_rays.
template <int W>
void occluded_single_rays(const BvhScene<W>& scene, std::span<const Ray> rays, std::span<std::uint8_t> out,
                          std::size_t begin, std::size_t end, bool interleaved);

}  // namespace mq::detail
