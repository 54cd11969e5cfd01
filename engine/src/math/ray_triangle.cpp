// Public single ray/triangle and ray/box tests; the kernels live in watertight.hpp and ray_aabb.hpp.
#include <cmath>

#include "math/ray_aabb.hpp"
#include "math/watertight.hpp"
#include "meshquery/geometry.hpp"

namespace mq {

RayHit intersect_ray_triangle(const Ray& ray, Vec3 v0, Vec3 v1, Vec3 v2) {
  RayHit out;
  const detail::WatertightRay w = detail::make_watertight_ray(ray);
  detail::TriangleHitT h;
  if (w.valid && detail::intersect_watertight(w, v0, v1, v2, w.tmax, h)) out = {h.t, h.u, h.v, true};
  return out;
}

RayInterval intersect_ray_aabb(const Ray& ray, const Aabb& box) {
  RayInterval out;
  float tnear, tfar;
  if (detail::ray_is_valid(ray) && detail::slab_test(ray, box, tnear, tfar)) out = {tnear, tfar, true};
  return out;
}

}  // namespace mq

namespace mq {

RayHit intersect_ray_plane(const Ray& ray, Vec3 n, float c) {
  RayHit out;
  if (!detail::ray_is_valid(ray) || !is_finite(n) || !std::isfinite(c)) return out;
  const double nd = double(n.x) * ray.direction.x + double(n.y) * ray.direction.y + double(n.z) * ray.direction.z;
  if (nd == 0.0) return out;  // parallel (or n = 0): no hit, also when the ray lies in the plane
  const double no = double(n.x) * ray.origin.x + double(n.y) * ray.origin.y + double(n.z) * ray.origin.z;
  const float t = float((double(c) - no) / nd);
  if (t >= ray.tmin && t <= ray.tmax) out = {t, 0.0f, 0.0f, true};
  return out;
}

}  // namespace mq
