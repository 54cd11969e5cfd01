#pragma once
// Small exact-enough geometry the bench needs for the reference side (Embree's point-query callback).
#include <algorithm>
#include <cmath>

#include "meshquery/types.hpp"

namespace mqb {

/// The point of triangle (a, b, c) closest to p, by Voronoi regions (Ericson, Real-Time Collision Detection,
/// 5.1.5). Degenerate triangles (zero area) fall back to the closest of the three edge segments, so the result
/// is finite for finite input.
inline mq::Vec3 closest_point_on_triangle(mq::Vec3 p, mq::Vec3 a, mq::Vec3 b, mq::Vec3 c) {
  const mq::Vec3 ab = b - a, ac = c - a, ap = p - a;
  const mq::Vec3 n = mq::cross(ab, ac);
  if (!(mq::dot(n, n) > 0.0f)) {
    auto on_segment = [&](mq::Vec3 s, mq::Vec3 e) {
      const mq::Vec3 d = e - s;
      const float dd = mq::dot(d, d);
      const float t = dd > 0.0f ? std::clamp(mq::dot(p - s, d) / dd, 0.0f, 1.0f) : 0.0f;
      return s + d * t;
    };
    mq::Vec3 best = on_segment(a, b);
    for (mq::Vec3 q : {on_segment(b, c), on_segment(c, a)})
      if (mq::dot(q - p, q - p) < mq::dot(best - p, best - p)) best = q;
    return best;
  }
  const float d1 = mq::dot(ab, ap), d2 = mq::dot(ac, ap);
  if (d1 <= 0.0f && d2 <= 0.0f) return a;
  const mq::Vec3 bp = p - b;
  const float d3 = mq::dot(ab, bp), d4 = mq::dot(ac, bp);
  if (d3 >= 0.0f && d4 <= d3) return b;
  const float vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0f && d1 >= 0.0f && d3 <= 0.0f) return a + ab * (d1 / (d1 - d3));
  const mq::Vec3 cp = p - c;
  const float d5 = mq::dot(ab, cp), d6 = mq::dot(ac, cp);
  if (d6 >= 0.0f && d5 <= d6) return c;
  const float vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0f && d2 >= 0.0f && d6 <= 0.0f) return a + ac * (d2 / (d2 - d6));
  const float va = d3 * d6 - d5 * d4;
  if (va <= 0.0f && (d4 - d3) >= 0.0f && (d5 - d6) >= 0.0f) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const float denom = 1.0f / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

}  // namespace mqb
