#include "kdtree/kd_ray.hpp"

namespace mq::detail {

KdRay::KdRay(const Ray& r) : ray(r) {
  valid = is_finite(r.origin) && is_finite(r.direction) && !(r.direction == Vec3{}) && !std::isnan(r.tmin) &&
          !std::isnan(r.tmax) && r.tmin <= r.tmax;
  for (int k = 0; k < 3; ++k) inv_d[k] = 1.0f / r.direction[k];
}

// PLACEHOLDER until the geometry work lands the watertight ray/triangle test on main.
bool KdRay::hit_triangle(const Triangle&, std::uint32_t, Hit&) const {
  throw Error("kdtree: ray queries not implemented yet (waiting for the watertight triangle test)");
}

}  // namespace mq::detail
