// Public single ray/triangle and ray/box tests; the kernels live in watertight.hpp and ray_aabb.hpp.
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
