// BvhScene<W> ray batches: TBB-parallel, choosing single-ray kernels (ray_single_kernels.cpp, which also holds the
// one-ray queries) or packet kernels (ray_packet.hpp). Every kernel returns, ray by ray, bitwise the answer of
// intersect_reference.
#include <algorithm>
#include <cmath>

#include "build/executor.hpp"
#include "bvh/bvh_scene.hpp"
#include "query/ray_packet.hpp"
#include "query/ray_single_kernels.hpp"

namespace mq::detail {
namespace {

/// The packet size a batch runs with (1 = single-ray kernel). Automatic: packets of 16 when a sample of the
/// batch looks coherent (batch_looks_coherent), else single rays.
std::size_t packet_size(Kernel k, std::span<const Ray> rays) {
  if (k == Kernel::automatic) k = batch_looks_coherent(rays) ? Kernel::packet16 : Kernel::single;
  return k == Kernel::packet16 ? 16 : k == Kernel::packet8 ? 8 : 1;
}

/// Closest hits of rays[0, n <= P) as one packet, falling back to single rays if the tree is too deep.
template <int W, int P>
void closest_packet(const BvhScene<W>& scene, packet_detail::LazyRootBox& root, std::span<const Ray> rays,
                    Hit* hits) {
  if (rays.size() == P) {  // a full packet: straight into the output
    if (!trace_packet<W, P, false>(scene.arrays(), root, rays, hits))
      for (std::size_t i = 0; i < P; ++i) hits[i] = scene.intersect(rays[i]);
    return;
  }
  Hit tmp[P];
  if (trace_packet<W, P, false>(scene.arrays(), root, rays, tmp)) {
    std::copy_n(tmp, rays.size(), hits);
  } else {
    for (std::size_t i = 0; i < rays.size(); ++i) hits[i] = scene.intersect(rays[i]);
  }
}

/// Occlusion of rays[0, n <= P) as one packet, falling back to single rays if the tree is too deep.
template <int W, int P>
void occluded_packet(const BvhScene<W>& scene, packet_detail::LazyRootBox& root, std::span<const Ray> rays,
                     std::uint8_t* out) {
  Hit tmp[P];
  if (trace_packet<W, P, true>(scene.arrays(), root, rays, tmp)) {
    for (std::size_t i = 0; i < rays.size(); ++i) out[i] = tmp[i].is_hit() ? 1 : 0;
  } else {
    for (std::size_t i = 0; i < rays.size(); ++i) out[i] = scene.occluded(rays[i]) ? 1 : 0;
  }
}

}  // namespace

bool batch_looks_coherent(std::span<const Ray> rays) {
  constexpr std::size_t group = 16, samples = 64;
  const std::size_t groups = rays.size() / group;
  if (groups == 0) return false;
  const std::size_t step = std::max<std::size_t>(1, groups / samples);
  std::size_t inspected = 0, coherent = 0;
  for (std::size_t g = 0; g < groups && inspected < samples; g += step, ++inspected) {
    const Ray* r = rays.data() + g * group;
    const float len0 = length(r[0].direction);
    bool ok = std::isfinite(len0) && len0 > 0.0f;
    for (std::size_t i = 1; ok && i < group; ++i) {
      // Same origin (up to 1e-4 of its magnitude) and directions within about 6 degrees of the first one.
      const Vec3 dd = r[i].origin - r[0].origin;
      const float scale = 1e-4f * (1.0f + std::fabs(r[0].origin.x) + std::fabs(r[0].origin.y) + std::fabs(r[0].origin.z));
      const float len = length(r[i].direction);
      ok = dot(dd, dd) <= scale * scale && dot(r[i].direction, r[0].direction) >= 0.995f * len * len0;
    }
    coherent += ok ? 1 : 0;
  }
  return 2 * coherent >= inspected;
}

template <int W>
void BvhScene<W>::intersect(std::span<const Ray> rays, std::span<Hit> hits, const QueryOptions& options) const {
  const std::size_t P = packet_size(options.kernel, rays);
  const std::size_t groups = (rays.size() + P - 1) / P;
  const bool interleaved = P == 1 && single_rays_interleave<W>(arrays_, rays);
  with_threads(options.threads, [&] {
    parallel_for(groups, std::max<std::size_t>(1, 256 / P), [&](std::size_t begin, std::size_t end) {
      if (P == 1) return intersect_single_rays<W>(*this, rays, hits, begin, end, interleaved);
      packet_detail::LazyRootBox root;  // per task: made by its first packet that reaches the tree
      for (std::size_t g = begin; g < end; ++g) {
        const std::size_t first = g * P, count = std::min(P, rays.size() - first);
        if (P == 8) {
          closest_packet<W, 8>(*this, root, rays.subspan(first, count), hits.data() + first);
        } else {
          closest_packet<W, 16>(*this, root, rays.subspan(first, count), hits.data() + first);
        }
      }
    });
  });
}

template <int W>
void BvhScene<W>::occluded(std::span<const Ray> rays, std::span<std::uint8_t> out, const QueryOptions& options) const {
  const std::size_t P = packet_size(options.kernel, rays);
  const std::size_t groups = (rays.size() + P - 1) / P;
  const bool interleaved = P == 1 && single_rays_interleave<W>(arrays_, rays);
  with_threads(options.threads, [&] {
    parallel_for(groups, std::max<std::size_t>(1, 256 / P), [&](std::size_t begin, std::size_t end) {
      if (P == 1) return occluded_single_rays<W>(*this, rays, out, begin, end, interleaved);
      packet_detail::LazyRootBox root;  // per task: made by its first packet that reaches the tree
      for (std::size_t g = begin; g < end; ++g) {
        const std::size_t first = g * P, count = std::min(P, rays.size() - first);
        if (P == 8) {
          occluded_packet<W, 8>(*this, root, rays.subspan(first, count), out.data() + first);
        } else {
          occluded_packet<W, 16>(*this, root, rays.subspan(first, count), out.data() + first);
        }
      }
    });
  });
}

template void BvhScene<4>::intersect(std::span<const Ray>, std::span<Hit>, const QueryOptions&) const;
template void BvhScene<4>::occluded(std::span<const Ray>, std::span<std::uint8_t>, const QueryOptions&) const;
template void BvhScene<8>::intersect(std::span<const Ray>, std::span<Hit>, const QueryOptions&) const;
template void BvhScene<8>::occluded(std::span<const Ray>, std::span<std::uint8_t>, const QueryOptions&) const;

}  // namespace mq::detail
