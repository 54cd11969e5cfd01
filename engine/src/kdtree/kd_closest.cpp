// KD-tree proximity queries: closest point (nearest-first, shrinking radius) and all triangles within a radius,
// with exactly the naive baseline's per-triangle computations and tie rules (accel/brute_force.hpp).
#include <cmath>

#include "kdtree/kd_point.hpp"
#include "kdtree/kdtree_scene.hpp"
#include "math/closest_triangle.hpp"
#include "meshquery/geometry.hpp"

namespace mq::detail {
namespace {

double triangle_box_distance2(DVec3 p, const Triangle& t) {
  const double px[3] = {p.x, p.y, p.z};
  double d2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double lo = std::fmin(t.v0[k], std::fmin(t.v1[k], t.v2[k]));
    const double hi = std::fmax(t.v0[k], std::fmax(t.v1[k], t.v2[k]));
    const double d = px[k] < lo ? lo - px[k] : (px[k] > hi ? px[k] - hi : 0.0);
    d2 += d * d;
  }
  return d2;
}

}  // namespace

ClosestPoint KdTreeScene::closest_point(Vec3 p, float max_dist) const {
  if (!is_finite(p) || !(max_dist >= 0.0f)) return ClosestPoint{};
  const DVec3 pd(p);
  TrianglePointD best;
  std::uint32_t best_prim = invalid_prim;
  kd_visit_near(arrays_, p, max_dist, [&](std::uint32_t first, std::uint32_t count, float& radius) {
    for (std::uint32_t i = first; i < first + count; ++i) {
      const std::uint32_t prim = arrays_.prim_indices[i];
      const Triangle tri = mesh().triangle(prim);
      // The distance to the triangle's box is a lower bound (exact here: double differences of floats); a triangle
      // whose box is clearly beyond the best cannot win, so skip the full computation.
      if (triangle_box_distance2(pd, tri) > best.dist2 * (1.0 + 1e-9)) continue;
      const TrianglePointD r = closest_point_on_triangle_d(pd, DVec3(tri.v0), DVec3(tri.v1), DVec3(tri.v2));
      if (r.dist2 < best.dist2 || (r.dist2 == best.dist2 && prim < best_prim)) {
        best = r;
        best_prim = prim;
      }
    }
    if (best_prim != invalid_prim) radius = std::fmin(radius, float(std::sqrt(best.dist2)));
  });
  return to_closest_point(best, best_prim, max_dist);
}

void KdTreeScene::triangles_within(Vec3 p, float radius, std::vector<std::uint32_t>& out) const {
  if (!is_finite(p) || !(radius >= 0.0f)) return;
  kd_visit_near(arrays_, p, radius, [&](std::uint32_t first, std::uint32_t count, float&) {
    for (std::uint32_t i = first; i < first + count; ++i) {
      const std::uint32_t prim = arrays_.prim_indices[i];
      const Triangle tri = mesh().triangle(prim);
      if (closest_point_on_triangle(p, tri.v0, tri.v1, tri.v2).distance <= radius) out.push_back(prim);
    }
  });
}

}  // namespace mq::detail
