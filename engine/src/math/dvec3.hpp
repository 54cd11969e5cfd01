#pragma once
// A double-precision 3-vector for the internal computations of the exact float32 primitives: every product and
// sum of finite floats stays finite in double, and differences of nearby floats are exact.
#include <cmath>

#include "meshquery/types.hpp"

namespace mq::detail {

struct DVec3 {
  double x = 0, y = 0, z = 0;

  DVec3() = default;
  constexpr DVec3(double x_, double y_, double z_) : x(x_), y(y_), z(z_) {}
  explicit constexpr DVec3(Vec3 v) : x(v.x), y(v.y), z(v.z) {}

  friend constexpr DVec3 operator+(DVec3 a, DVec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
  friend constexpr DVec3 operator-(DVec3 a, DVec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
  friend constexpr DVec3 operator*(DVec3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
  friend constexpr DVec3 operator*(double s, DVec3 a) { return {a.x * s, a.y * s, a.z * s}; }
};

constexpr double dot(DVec3 a, DVec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
constexpr DVec3 cross(DVec3 a, DVec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline Vec3 to_float(DVec3 a) { return {float(a.x), float(a.y), float(a.z)}; }
/// Linear interpolation a + t*(b - a), exact at t = 0 and t = 1.
inline DVec3 lerp(DVec3 a, DVec3 b, double t) { return t == 1.0 ? b : a + (b - a) * t; }

/// Parameter in [0, 1] of the point of segment [a, b] closest to p (0 for a zero-length segment).
inline double segment_parameter(DVec3 p, DVec3 a, DVec3 b) {
  const DVec3 ab = b - a;
  const double len2 = dot(ab, ab);
  if (!(len2 > 0.0)) return 0.0;
  const double t = dot(p - a, ab) / len2;
  return t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
}

}  // namespace mq::detail
