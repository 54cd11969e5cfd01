// BvhScene<W>'s one-ray queries (ray_single.hpp) and the one-at-a-time single-ray batch loop (ray_batch1.hpp)
// for its batches (ray_single_kernels.hpp). Every answer is, ray by ray, bitwise that of intersect_reference.
#include "bvh/bvh_scene.hpp"
#include "query/ray_batch1.hpp"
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
void intersect_single_rays(const BvhScene<W>& scene, std::span<const Ray> rays, std::span<Hit> hits,
                           std::size_t begin, std::size_t end) {
  trace_batch1<W, false>(
      scene.arrays(), rays.data(), begin, end, [&](std::size_t i, const Hit& h) { hits[i] = h; },
      [&](std::size_t i) { hits[i] = scene.intersect(rays[i]); });
}

template <int W>
void occluded_single_rays(const BvhScene<W>& scene, std::span<const Ray> rays, std::span<std::uint8_t> out,
                          std::size_t begin, std::size_t end) {
  trace_batch1<W, true>(
      scene.arrays(), rays.data(), begin, end, [&](std::size_t i, const Hit& h) { out[i] = h.is_hit() ? 1 : 0; },
      [&](std::size_t i) { out[i] = scene.occluded(rays[i]) ? 1 : 0; });
}

template Hit BvhScene<4>::intersect(const Ray&) const;
template bool BvhScene<4>::occluded(const Ray&) const;
template Hit BvhScene<8>::intersect(const Ray&) const;
template bool BvhScene<8>::occluded(const Ray&) const;
template void intersect_single_rays<4>(const BvhScene<4>&, std::span<const Ray>, std::span<Hit>, std::size_t,
                                       std::size_t);
template void intersect_single_rays<8>(const BvhScene<8>&, std::span<const Ray>, std::span<Hit>, std::size_t,
                                       std::size_t);
template void occluded_single_rays<4>(const BvhScene<4>&, std::span<const Ray>, std::span<std::uint8_t>,
                                      std::size_t, std::size_t);
template void occluded_single_rays<8>(const BvhScene<8>&, std::span<const Ray>, std::span<std::uint8_t>,
                                      std::size_t, std::size_t);

}  // namespace mq::detail
