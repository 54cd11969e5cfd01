#include "support/reference64.hpp"

#include <algorithm>
#include <cmath>

namespace mq::ref {

D3 d3(Vec3 v) { return {v.x, v.y, v.z}; }
D3 operator+(D3 a, D3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
D3 operator-(D3 a, D3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
D3 operator*(D3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
double dot(D3 a, D3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
D3 cross(D3 a, D3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
double norm(D3 a) { return std::sqrt(dot(a, a)); }
double dist(D3 a, D3 b) { return norm(a - b); }

bool ray_triangle(D3 o, D3 d, D3 a, D3 b, D3 c, double& t, double& u, double& v) {
  const D3 e1 = b - a, e2 = c - a;
  const D3 p = cross(d, e2);
  const double det = dot(e1, p);
  if (std::fabs(det) < 1e-300) return false;
  const double inv = 1.0 / det;
  const D3 s = o - a;
  u = dot(s, p) * inv;
  if (u < 0.0 || u > 1.0) return false;
  const D3 q = cross(s, e1);
  v = dot(d, q) * inv;
  if (v < 0.0 || u + v > 1.0) return false;
  t = dot(e2, q) * inv;
  return true;
}

D3 closest_on_triangle(D3 p, D3 a, D3 b, D3 c, double& u, double& v) {
  const D3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return u = 0, v = 0, a;
  const D3 bp = p - b;
  const double d3v = dot(ab, bp), d4 = dot(ac, bp);
  if (d3v >= 0 && d4 <= d3v) return u = 1, v = 0, b;
  const double vc = d1 * d4 - d3v * d2;
  if (vc <= 0 && d1 >= 0 && d3v <= 0) {
    const double w = d1 / (d1 - d3v);
    return u = w, v = 0, a + ab * w;
  }
  const D3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return u = 0, v = 1, c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return u = 0, v = w, a + ac * w;
  }
  const double va = d3v * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3v) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3v) / ((d4 - d3v) + (d5 - d6));
    return u = 1 - w, v = w, b + (c - b) * w;
  }
  const double denom = 1.0 / (va + vb + vc);
  u = vb * denom;
  v = vc * denom;
  return a + ab * u + ac * v;
}

D3 closest_on_segment(D3 p, D3 a, D3 b) {
  const D3 ab = b - a;
  const double l2 = dot(ab, ab);
  if (l2 == 0) return a;
  const double t = std::clamp(dot(p - a, ab) / l2, 0.0, 1.0);
  return a + ab * t;
}

bool ray_box(D3 o, D3 d, D3 lo, D3 hi, double& tnear, double& tfar) {
  const double oo[3] = {o.x, o.y, o.z}, dd[3] = {d.x, d.y, d.z}, l[3] = {lo.x, lo.y, lo.z}, h[3] = {hi.x, hi.y, hi.z};
  tnear = -INFINITY;
  tfar = INFINITY;
  for (int k = 0; k < 3; ++k) {
    double a = (l[k] - oo[k]) / dd[k], b = (h[k] - oo[k]) / dd[k];
    if (a > b) std::swap(a, b);
    tnear = std::max(tnear, a);
    tfar = std::min(tfar, b);
  }
  return tnear <= tfar;
}

}  // namespace mq::ref
