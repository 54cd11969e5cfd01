#pragma once
#include <cmath>
#include <cstdint>
// Double-precision core of closest_point_on_triangle (see closest_triangle.cpp), shared by the brute-force scenes.
#include <limits>

#include "math/dvec3.hpp"

namespace mq::detail {

struct TrianglePointD {
  DVec3 point;
  double u = 0, v = 0;  ///< point = (1-u-v) a + u b + v c
  double dist2 = std::numeric_limits<double>::infinity();
};

/// Precondition: all inputs finite (as doubles converted from finite floats).
TrianglePointD closest_point_on_triangle_d(DVec3 p, DVec3 a, DVec3 b, DVec3 c);

/// The float32 answer for the winning candidate `best` on triangle `prim`: "not found" when prim is invalid or the
/// float distance exceeds max_dist. Every structure finishes its closest-point query with it, so all agree bitwise.
inline ClosestPoint to_closest_point(const TrianglePointD& best, std::uint32_t prim, float max_dist) {
  ClosestPoint out;
  if (prim == invalid_prim) return out;
  const float distance = float(std::sqrt(best.dist2));
  if (!(distance <= max_dist)) return out;
  out.point = to_float(best.point);
  out.distance = distance;
  out.u = float(best.u);
  out.v = float(best.v);
  out.prim = prim;
  return out;
}

}  // namespace mq::detail
