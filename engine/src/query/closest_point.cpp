// Closest point and all-triangles-within-radius queries on the W-wide BVH.
//
// The SIMD kernels (point to W boxes, point to W triangles) only filter: every triangle that could change the
// answer is decided by the scalar reference closest_on_triangle with the same rule as the naive scene, so the BVH
// returns exactly the naive answer (same prim, same point, same distance), ties going to the smaller prim id.
#include <cmath>

#include "bvh/bvh_scene.hpp"
#include "query/closest_point_scalar.hpp"
#include "query/closest_traversal.hpp"
#include "simd/point_triangle_distance.hpp"

namespace mq::detail {

namespace {

/// The squared SIMD distances of a block's lanes, and the bit set of its real (non-padding) lanes whose distance
/// is not above bound2 (NaN lanes included: the reference decides them).
template <int W>
std::uint32_t candidate_lanes(const TriangleBlock<W>& blk, Vec3 p, float bound2, float (&d2)[W]) {
  const simd::vfloat<W> d = point_triangle_distance2<W>(blk, p);
  simd::store<W>(d2, d);
  const simd::vint<W> prims = simd::load_int<W>(blk.prim);
  const std::uint32_t padding = simd::movemask<W>(simd::as_fmask<W>(prims == simd::vint<W>(-1)));
  return ~(simd::movemask<W>(d > simd::vfloat<W>(bound2)) | padding) & ((1u << W) - 1u);
}

template <int W>
PointOnTriangle lane_closest(const TriangleBlock<W>& blk, int i, Vec3 p) {
  return closest_on_triangle(p, Vec3{blk.v0_x[i], blk.v0_y[i], blk.v0_z[i]},
                             Vec3{blk.v1_x[i], blk.v1_y[i], blk.v1_z[i]}, Vec3{blk.v2_x[i], blk.v2_y[i], blk.v2_z[i]});
}

}  // namespace

template <int W>
ClosestPoint BvhScene<W>::closest_point(Vec3 p, float max_dist) const {
  const auto& nodes = arrays_.nodes;
  // Nothing to find: no finite triangle, a non-finite point, or a NaN / negative range.
  if (nodes.empty() || !is_finite(p) || !(max_dist >= 0.0f)) return ClosestPoint{};

  const float slack = closest_slack(nodes[0], p);
  ClosestPoint best;
  best.distance = max_dist;  // inclusive: a triangle at exactly max_dist is found
  float bound = max_dist + slack;
  float bound2 = bound * bound;

  traverse_nearest<W>(nodes, arrays_.blocks, p, bound2, [&](const TriangleBlock<W>& blk) {
    alignas(64) float d2[W];
    for (std::uint32_t bits = candidate_lanes(blk, p, bound2, d2); bits != 0; bits = simd::clear_first(bits)) {
      const int i = simd::first_bit(bits);
      if (d2[i] > bound2) continue;  // overtaken by a lane of this block
      const PointOnTriangle q = lane_closest(blk, i, p);
      if (q.distance < best.distance || (q.distance == best.distance && blk.prim[i] < best.prim)) {
        best = ClosestPoint{q.point, q.distance, q.u, q.v, blk.prim[i], 0};
        bound = best.distance + slack;
        bound2 = bound * bound;
      }
    }
  });
  return best.is_found() ? best : ClosestPoint{};
}

template <int W>
void BvhScene<W>::triangles_within(Vec3 p, float radius, std::vector<std::uint32_t>& out) const {
  const auto& nodes = arrays_.nodes;
  if (nodes.empty() || !is_finite(p) || !(radius >= 0.0f)) return;
  const float bound = radius + closest_slack(nodes[0], p);
  const float bound2 = bound * bound;
  traverse_nearest<W>(nodes, arrays_.blocks, p, bound2, [&](const TriangleBlock<W>& blk) {
    alignas(64) float d2[W];
    for (std::uint32_t bits = candidate_lanes(blk, p, bound2, d2); bits != 0; bits = simd::clear_first(bits)) {
      const int i = simd::first_bit(bits);
      if (lane_closest(blk, i, p).distance <= radius) out.push_back(blk.prim[i]);
    }
  });
}

template ClosestPoint BvhScene<4>::closest_point(Vec3, float) const;
template ClosestPoint BvhScene<8>::closest_point(Vec3, float) const;
template void BvhScene<4>::triangles_within(Vec3, float, std::vector<std::uint32_t>&) const;
template void BvhScene<8>::triangles_within(Vec3, float, std::vector<std::uint32_t>&) const;

}  // namespace mq::detail
