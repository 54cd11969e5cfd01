#include "accel/brute_force.hpp"

#include <cmath>

#include "math/closest_triangle.hpp"
#include "math/watertight.hpp"
#include "meshquery/geometry.hpp"

namespace mq::detail {

std::vector<std::uint32_t> finite_triangles(const Mesh& mesh) {
  std::vector<std::uint32_t> prims;
  prims.reserve(mesh.triangle_count());
  for (std::size_t i = 0; i < mesh.triangle_count(); ++i)
    if (mesh.is_finite_triangle(i)) prims.push_back(static_cast<std::uint32_t>(i));
  return prims;
}

SceneStats prim_list_stats(Structure structure, const Mesh& mesh, std::size_t prim_count, std::size_t extra_bytes,
                           double build_seconds) {
  SceneStats s;
  s.structure = structure;
  s.triangles = mesh.triangle_count();
  s.referenced_triangles = prim_count;
  s.bytes = prim_count * sizeof(std::uint32_t) + extra_bytes;
  s.bytes_per_triangle = s.triangles ? double(s.bytes) / double(s.triangles) : 0.0;
  s.build_seconds = build_seconds;
  return s;
}

Hit brute_force_intersect(const Mesh& mesh, std::span<const std::uint32_t> prims, const Ray& ray) {
  Hit best;
  const WatertightRay w = make_watertight_ray(ray);
  if (!w.valid) return best;
  float tmax = w.tmax;
  for (std::uint32_t prim : prims) {
    const Triangle tri = mesh.triangle(prim);
    TriangleHitT h;
    if (intersect_watertight(w, tri.v0, tri.v1, tri.v2, tmax, h) && (!best.is_hit() || h.t < best.t)) {
      best = {h.t, prim, h.u, h.v};
      tmax = h.t;
    }
  }
  return best;
}

bool brute_force_occluded(const Mesh& mesh, std::span<const std::uint32_t> prims, const Ray& ray) {
  const WatertightRay w = make_watertight_ray(ray);
  if (!w.valid) return false;
  for (std::uint32_t prim : prims) {
    const Triangle tri = mesh.triangle(prim);
    TriangleHitT h;
    if (intersect_watertight(w, tri.v0, tri.v1, tri.v2, w.tmax, h)) return true;
  }
  return false;
}

ClosestPoint brute_force_closest_point(const Mesh& mesh, std::span<const std::uint32_t> prims, Vec3 p,
                                       float max_dist) {
  if (!is_finite(p) || !(max_dist >= 0.0f)) return ClosestPoint{};
  const DVec3 pd(p);
  TrianglePointD best;
  std::uint32_t best_prim = invalid_prim;
  for (std::uint32_t prim : prims) {
    const Triangle tri = mesh.triangle(prim);
    const TrianglePointD r = closest_point_on_triangle_d(pd, DVec3(tri.v0), DVec3(tri.v1), DVec3(tri.v2));
    if (r.dist2 < best.dist2) {
      best = r;
      best_prim = prim;
    }
  }
  return to_closest_point(best, best_prim, max_dist);
}

void brute_force_triangles_within(const Mesh& mesh, std::span<const std::uint32_t> prims, Vec3 p, float radius,
                                  std::vector<std::uint32_t>& out) {
  if (!is_finite(p) || !(radius >= 0.0f)) return;
  for (std::uint32_t prim : prims) {
    const Triangle tri = mesh.triangle(prim);
    if (closest_point_on_triangle(p, tri.v0, tri.v1, tri.v2).distance <= radius) out.push_back(prim);
  }
}

}  // namespace mq::detail

namespace mq {
ClosestPoint closest_point_on_mesh(const Mesh& mesh, Vec3 p, float max_dist) {
  const std::vector<std::uint32_t> prims = detail::finite_triangles(mesh);
  return detail::brute_force_closest_point(mesh, prims, p, max_dist);
}
}  // namespace mq
