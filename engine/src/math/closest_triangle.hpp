#pragma once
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

}  // namespace mq::detail
