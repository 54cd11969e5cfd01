// BvhScene<W> ray batches: TBB-parallel, choosing the one-at-a-time single-ray loop (ray_single_kernels.cpp, which
// also holds the one-ray queries), the interleaved single-ray loop (ray_interleaved.hpp) or packet kernels
// (ray_packet.hpp). Every kernel returns, ray by ray, bitwise the answer of
// intersect_reference.
#include <algorithm>
#include <cmath>

#include <unistd.h>

#include "build/executor.hpp"
#include "bvh/bvh_scene.hpp"
#include "query/ray_interleaved.hpp"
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

/// Rays in flight in the single-ray batch kernel when it interleaves (ray_interleaved.hpp). CPU time, BVH8, one
/// thread, random closest-hit rays, against Embree's rtcIntersect1 in the same process: armadillo_s2 (832K) 1 / 4 /
/// 8 / 12 in flight 0.86 / 1.07 / 1.24 / 1.25-1.28 (noisy), armadillo_s4 (13.3M) 0.87 / 1.34 / 1.53-1.60 (before
/// prefetch_next took whole leaves).
constexpr int in_flight = 8;
/// Trees from this size up (nodes and triangle blocks) are traversed with several rays in flight: 4x the L2 cache
/// of a core (sysconf; 512 KiB when unknown, giving 2 MiB). Our/Embree CPU time, 8 in flight vs the plain loop, one
/// thread. Zen 3 (512 KiB L2): armadillo (2.6 MB) random closest 1.07-1.14 -> 1.16-1.56, random any 0.90-1.05 ->
/// 1.19-1.37, shadow 1.39-1.61 -> 1.80-1.90; sphere20k (1.0 MB) random closest 0.79-0.87 -> 0.82-0.93, random any
/// unchanged, shadow 0.78-0.81 -> 0.67-0.70. Zen 5 (1 MiB L2), min of 3 runs, the other way round (plain loop vs 8
/// in flight): armadillo random closest 0.97 -> 1.07, random any 0.94 -> 0.99, shadow 1.07 -> 1.25; sphere20k
/// interleaved is slower still (0.91 / 0.87 / 0.75 against 1.01 / 1.03 / 1.02). So the limit follows the L2 size.
std::size_t interleave_min_bytes() {
  static const std::size_t bytes = [] {
#ifdef _SC_LEVEL2_CACHE_SIZE  // glibc
    const long l2 = ::sysconf(_SC_LEVEL2_CACHE_SIZE);
#else
    const long l2 = 0;
#endif
    return 4 * (l2 > 0 ? static_cast<std::size_t>(l2) : std::size_t{512} << 10);
  }();
  return bytes;
}

/// Whether a single-ray batch runs interleaved: only when the tree is well beyond the L2 cache and the rays
/// are incoherent, so that each ray waits on memory and other rays' work can fill the wait. On a cache-resident
/// tree, or for coherent rays (which find their nodes in cache, left there by their neighbours), interleaving only
/// adds work (camera rays, 8 in flight: armadillo 0.89-0.92 -> 0.71, sphere20k 0.85-1.02 -> 0.65 of Embree's
/// speed): the one-at-a-time loop (ray_batch1.hpp) is kept.
template <int W>
bool interleave(const BvhArrays<W>& bvh, std::span<const Ray> rays) {
  const std::size_t bytes = bvh.nodes.size() * sizeof(WideNode<W>) + bvh.blocks.size() * sizeof(TriangleBlock<W>);
  return bytes >= interleave_min_bytes() && !batch_looks_coherent(rays);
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
  const bool interleaved = P == 1 && interleave(arrays_, rays);
  with_threads(options.threads, [&] {
    parallel_for(groups, std::max<std::size_t>(1, 256 / P), [&](std::size_t begin, std::size_t end) {
      if (interleaved) {
        trace_interleaved<W, false, in_flight>(
            arrays_, rays.data(), begin, end, [&](std::size_t i, const Hit& h) { hits[i] = h; },
            [&](std::size_t i) { hits[i] = intersect(rays[i]); });
        return;
      }
      if (P == 1) return intersect_single_rays<W>(*this, rays, hits, begin, end);
      packet_detail::LazyRootBox root;  // per task: made by its first packet that reaches the tree
      for (std::size_t g = begin; g < end; ++g) {
        const std::size_t first = g * P, count = std::min(P, rays.size() - first);
        packet_detail::prefetch_rays(rays, first + packet_detail::prefetch_rays_ahead, P);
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
  const bool interleaved = P == 1 && interleave(arrays_, rays);
  with_threads(options.threads, [&] {
    parallel_for(groups, std::max<std::size_t>(1, 256 / P), [&](std::size_t begin, std::size_t end) {
      if (interleaved) {
        trace_interleaved<W, true, in_flight>(
            arrays_, rays.data(), begin, end, [&](std::size_t i, const Hit& h) { out[i] = h.is_hit() ? 1 : 0; },
            [&](std::size_t i) { out[i] = occluded(rays[i]) ? 1 : 0; });
        return;
      }
      if (P == 1) return occluded_single_rays<W>(*this, rays, out, begin, end);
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
