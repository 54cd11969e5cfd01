#pragma once
// Scalar slab test (Kay & Kajiya 1986) with exact handling of zero direction components: the reference for the
// BVH's precomputed-inverse-direction node tests.
#include "meshquery/types.hpp"

namespace mq::detail {

/// Intersects the valid ray `r` (see ray_is_valid) with the closed box `b`; on success [tnear, tfar] is the
/// part of [r.tmin, r.tmax] inside the box (tnear <= tfar). Empty or NaN boxes miss.
inline bool slab_test(const Ray& r, const Aabb& b, float& tnear, float& tfar) {
  float t0 = r.tmin, t1 = r.tmax;
  for (int k = 0; k < 3; ++k) {
    const float o = r.origin[k], d = r.direction[k], lo = b.lo[k], hi = b.hi[k];
    if (!(lo <= hi)) return false;  // empty or NaN
    if (d == 0.0f) {
      if (o < lo || o > hi) return false;  // parallel to the slab and outside it
      continue;                            // parallel and inside: no constraint
    }
    // Divide (not multiply by 1/d): for d != 0 and finite numerators this never gives NaN, even when 1/d = inf.
    float ta = (lo - o) / d, tb = (hi - o) / d;
    if (ta > tb) {
      float tmp = ta;
      ta = tb;
      tb = tmp;
    }
    if (ta > t0) t0 = ta;
    if (tb < t1) t1 = tb;
  }
  tnear = t0;
  tfar = t1;
  return t0 <= t1;
}

}  // namespace mq::detail
