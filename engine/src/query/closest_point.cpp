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
    float d2[W];
    point_triangle_distance2(blk, p, d2);
    for (int i = 0; i < W; ++i) {
      if (blk.prim[i] == invalid_prim || d2[i] > bound2) continue;  // NaN lanes fall through to the reference
      const Vec3 a{blk.v0_x[i], blk.v0_y[i], blk.v0_z[i]};
      const Vec3 b{blk.v1_x[i], blk.v1_y[i], blk.v1_z[i]};
      const Vec3 c{blk.v2_x[i], blk.v2_y[i], blk.v2_z[i]};
      const PointOnTriangle q = closest_on_triangle(p, a, b, c);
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
    float d2[W];
    point_triangle_distance2(blk, p, d2);
    for (int i = 0; i < W; ++i) {
      if (blk.prim[i] == invalid_prim || d2[i] > bound2) continue;
      const Vec3 a{blk.v0_x[i], blk.v0_y[i], blk.v0_z[i]};
      const Vec3 b{blk.v1_x[i], blk.v1_y[i], blk.v1_z[i]};
      const Vec3 c{blk.v2_x[i], blk.v2_y[i], blk.v2_z[i]};
      if (closest_on_triangle(p, a, b, c).distance <= radius) out.push_back(blk.prim[i]);
    }
  });
}

template ClosestPoint BvhScene<4>::closest_point(Vec3, float) const;
template ClosestPoint BvhScene<8>::closest_point(Vec3, float) const;
template void BvhScene<4>::triangles_within(Vec3, float, std::vector<std::uint32_t>&) const;
template void BvhScene<8>::triangles_within(Vec3, float, std::vector<std::uint32_t>&) const;

}  // namespace mq::detail
