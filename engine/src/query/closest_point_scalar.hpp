#pragma once
// The scalar closest point on one triangle that every closest-point query decides with (the SIMD kernels only
// filter), so all structures return bitwise-identical answers. TEMPORARY body until geometry.hpp lands.
#include <cmath>

#include "meshquery/types.hpp"

namespace mq::detail {

struct PointOnTriangle {
  Vec3 point;
  float distance = inf;
  float u = 0.0f, v = 0.0f;
};

inline PointOnTriangle closest_on_triangle(Vec3 p, Vec3 a, Vec3 b, Vec3 c) {
  struct D { double x, y, z; };
  auto sub = [](Vec3 s, Vec3 t) { return D{double(s.x) - t.x, double(s.y) - t.y, double(s.z) - t.z}; };
  auto dt = [](D s, D t) { return s.x * t.x + s.y * t.y + s.z * t.z; };
  D ab = sub(b, a), ac = sub(c, a), ap = sub(p, a);
  double best = INFINITY, bu = 0, bv = 0;
  auto seg = [&](D d, D e, double u0, double v0, double du, double dv) {
    double ee = dt(e, e), t = ee > 0 ? std::fmin(std::fmax(dt(d, e) / ee, 0.0), 1.0) : 0.0;
    D r{d.x - t * e.x, d.y - t * e.y, d.z - t * e.z};
    double q = dt(r, r);
    if (q < best) best = q, bu = u0 + t * du, bv = v0 + t * dv;
  };
  seg(ap, ab, 0, 0, 1, 0);
  seg(sub(p, b), sub(c, b), 1, 0, -1, 1);
  seg(sub(p, c), sub(a, c), 0, 1, 0, -1);
  double d00 = dt(ab, ab), d01 = dt(ab, ac), d11 = dt(ac, ac), den = d00 * d11 - d01 * d01;
  if (den > 0) {
    double d20 = dt(ap, ab), d21 = dt(ap, ac);
    double u = (d11 * d20 - d01 * d21) / den, v = (d00 * d21 - d01 * d20) / den;
    if (u >= 0 && v >= 0 && u + v <= 1) {
      D r{ap.x - u * ab.x - v * ac.x, ap.y - u * ab.y - v * ac.y, ap.z - u * ab.z - v * ac.z};
      double q = dt(r, r);
      if (q <= best) best = q, bu = u, bv = v;
    }
  }
  PointOnTriangle out;
  out.u = float(bu);
  out.v = float(bv);
  out.point = {float(a.x + bu * ab.x + bv * ac.x), float(a.y + bu * ab.y + bv * ac.y), float(a.z + bu * ab.z + bv * ac.z)};
  out.distance = float(std::sqrt(best));
  return out;
}

}  // namespace mq::detail
