// BvhScene<W>'s one-ray queries and the single-ray side of its batches (ray_single_kernels.hpp): the one-ray
// kernel (ray_single.hpp), the one-at-a-time batch loop (ray_batch1.hpp) and the interleaved one
// (ray_interleaved.hpp). Every answer is, ray by ray, bitwise that of intersect_reference.
#include <unistd.h>

#include "bvh/bvh_scene.hpp"
#include "query/ray_batch1.hpp"
#include "query/ray_interleaved.hpp"
#include "query/ray_single.hpp"
#include "query/ray_single_kernels.hpp"

namespace mq::detail {
namespace {

/// Closest hit of one ray with the single-ray kernel; false when the tree is too deep for its stack.
template <int W>
bool closest1(const BvhArrays<W>& bvh, const Ray& ray, Hit& hit) {
  hit = Hit{};
  const NodeRay n = make_node_ray<W>(ray);  // validity checked once, before any traversal
  if (!n.valid || bvh.nodes.empty()) return true;
  LazyWatertightRay<W> w(ray);
  if (n.robust) return trace1<W, false, true>(bvh, NodeRayV<W>(n, std::true_type{}), w, ChildRef::make_inner(0), hit);
  return trace1<W, false, false>(bvh, NodeRayV<W>(n, std::false_type{}), w, ChildRef::make_inner(0), hit);
}

/// Any hit of one ray; false when the tree is too deep for its stack.
template <int W>
bool any1(const BvhArrays<W>& bvh, const Ray& ray, bool& occluded) {
  occluded = false;
  const NodeRay n = make_node_ray<W>(ray);
  if (!n.valid || bvh.nodes.empty()) return true;
  LazyWatertightRay<W> w(ray);
  Hit hit;
  const bool complete =
      n.robust ? trace1<W, true, true>(bvh, NodeRayV<W>(n, std::true_type{}), w, ChildRef::make_inner(0), hit)
               : trace1<W, true, false>(bvh, NodeRayV<W>(n, std::false_type{}), w, ChildRef::make_inner(0), hit);
  occluded = hit.is_hit();
  return complete;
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

template <int W>
Hit BvhScene<W>::intersect(const Ray& ray) const {
  Hit hit;
  if (!closest1<W>(arrays_, ray, hit)) return intersect_reference(ray);
  return hit;
}

template <int W>
bool BvhScene<W>::occluded(const Ray& ray) const {
  bool occ = false;
  if (!any1<W>(arrays_, ray, occ)) return occluded_reference(ray);
  return occ;
}

template <int W>
bool single_rays_interleave(const BvhArrays<W>& bvh, std::span<const Ray> rays) {
  return interleave<W>(bvh, rays);
}

template <int W>
void intersect_single_rays(const BvhScene<W>& scene, std::span<const Ray> rays, std::span<Hit> hits,
                           std::size_t begin, std::size_t end, bool interleaved) {
  const auto done = [&](std::size_t i, const Hit& h) { hits[i] = h; };
  const auto slow = [&](std::size_t i) { hits[i] = scene.intersect(rays[i]); };
  if (interleaved) {
    trace_interleaved<W, false, in_flight>(scene.arrays(), rays.data(), begin, end, done, slow);
  } else {
    trace_batch1<W, false>(scene.arrays(), rays.data(), begin, end, done, slow);
  }
}

template <int W>
void occluded_single_rays(const BvhScene<W>& scene, std::span<const Ray> rays, std::span<std::uint8_t> out,
                          std::size_t begin, std::size_t end, bool interleaved) {
  const auto done = [&](std::size_t i, const Hit& h) { out[i] = h.is_hit() ? 1 : 0; };
  const auto slow = [&](std::size_t i) { out[i] = scene.occluded(rays[i]) ? 1 : 0; };
  if (interleaved) {
    trace_interleaved<W, true, in_flight>(scene.arrays(), rays.data(), begin, end, done, slow);
  } else {
    trace_batch1<W, true>(scene.arrays(), rays.data(), begin, end, done, slow);
  }
}

template Hit BvhScene<4>::intersect(const Ray&) const;
template bool BvhScene<4>::occluded(const Ray&) const;
template Hit BvhScene<8>::intersect(const Ray&) const;
template bool BvhScene<8>::occluded(const Ray&) const;
template bool single_rays_interleave<4>(const BvhArrays<4>&, std::span<const Ray>);
template bool single_rays_interleave<8>(const BvhArrays<8>&, std::span<const Ray>);
template void intersect_single_rays<4>(const BvhScene<4>&, std::span<const Ray>, std::span<Hit>, std::size_t,
                                       std::size_t, bool);
template void intersect_single_rays<8>(const BvhScene<8>&, std::span<const Ray>, std::span<Hit>, std::size_t,
                                       std::size_t, bool);
template void occluded_single_rays<4>(const BvhScene<4>&, std::span<const Ray>, std::span<std::uint8_t>,
                                      std::size_t, std::size_t, bool);
template void occluded_single_rays<8>(const BvhScene<8>&, std::span<const Ray>, std::span<std::uint8_t>,
                                      std::size_t, std::size_t, bool);

}  // namespace mq::detail
