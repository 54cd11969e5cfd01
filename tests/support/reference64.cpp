#include "support/reference64.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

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

namespace {

double orient2(D3 a, D3 b, D3 c) { return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x); }

bool on_seg(D3 a, D3 b, D3 p) {
  return std::min(a.x, b.x) <= p.x && p.x <= std::max(a.x, b.x) && std::min(a.y, b.y) <= p.y &&
         p.y <= std::max(a.y, b.y);
}

bool in_tri_2d(D3 p, D3 a, D3 b, D3 c) {
  const double o0 = orient2(a, b, p), o1 = orient2(b, c, p), o2 = orient2(c, a, p);
  return (o0 >= 0 && o1 >= 0 && o2 >= 0) || (o0 <= 0 && o1 <= 0 && o2 <= 0);
}

// Interval of triangle (v0, v1, v2) with plane distances d on the intersection line, projected on axis k.
bool interval(const D3 v[3], const double d[3], int k, double& lo, double& hi) {
  auto coord = [&](D3 p) { return k == 0 ? p.x : (k == 1 ? p.y : p.z); };
  // Find the vertex alone on its side.
  int iso = -1;
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3, l = (i + 2) % 3;
    if ((d[i] > 0 && d[j] <= 0 && d[l] <= 0) || (d[i] < 0 && d[j] >= 0 && d[l] >= 0)) iso = i;
  }
  if (iso < 0) return false;
  const int j = (iso + 1) % 3, l = (iso + 2) % 3;
  const double pi = coord(v[iso]);
  const double t1 = pi + (coord(v[j]) - pi) * d[iso] / (d[iso] - d[j]);
  const double t2 = pi + (coord(v[l]) - pi) * d[iso] / (d[iso] - d[l]);
  lo = std::min(t1, t2);
  hi = std::max(t1, t2);
  return true;
}

}  // namespace

bool segments_intersect_2d(D3 a, D3 b, D3 c, D3 d) {
  const double o1 = orient2(a, b, c), o2 = orient2(a, b, d), o3 = orient2(c, d, a), o4 = orient2(c, d, b);
  if (((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0))) return true;
  return (o1 == 0 && on_seg(a, b, c)) || (o2 == 0 && on_seg(a, b, d)) || (o3 == 0 && on_seg(c, d, a)) ||
         (o4 == 0 && on_seg(c, d, b));
}

bool triangles_intersect_2d(D3 a0, D3 a1, D3 a2, D3 b0, D3 b1, D3 b2) {
  const D3 A[3] = {a0, a1, a2}, B[3] = {b0, b1, b2};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (segments_intersect_2d(A[i], A[(i + 1) % 3], B[j], B[(j + 1) % 3])) return true;
  return in_tri_2d(a0, b0, b1, b2) || in_tri_2d(b0, a0, a1, a2);
}

bool triangles_intersect(D3 a0, D3 a1, D3 a2, D3 b0, D3 b1, D3 b2) {
  const D3 A[3] = {a0, a1, a2}, B[3] = {b0, b1, b2};
  const D3 nb = cross(b1 - b0, b2 - b0), na = cross(a1 - a0, a2 - a0);
  double da[3], db[3];
  for (int i = 0; i < 3; ++i) da[i] = dot(nb, A[i] - b0), db[i] = dot(na, B[i] - a0);
  if ((da[0] > 0 && da[1] > 0 && da[2] > 0) || (da[0] < 0 && da[1] < 0 && da[2] < 0)) return false;
  if ((db[0] > 0 && db[1] > 0 && db[2] > 0) || (db[0] < 0 && db[1] < 0 && db[2] < 0)) return false;
  const D3 dir = cross(na, nb);
  const int k = (std::fabs(dir.x) >= std::fabs(dir.y) && std::fabs(dir.x) >= std::fabs(dir.z))
                    ? 0
                    : (std::fabs(dir.y) >= std::fabs(dir.z) ? 1 : 2);
  double alo, ahi, blo, bhi;
  if (!interval(A, da, k, alo, ahi) || !interval(B, db, k, blo, bhi)) return false;
  return alo <= bhi && blo <= ahi;
}

bool triangle_box(D3 a, D3 b, D3 c, D3 lo, D3 hi) {
  std::vector<D3> poly = {a, b, c};
  const double l[3] = {lo.x, lo.y, lo.z}, h[3] = {hi.x, hi.y, hi.z};
  auto coord = [](D3 p, int k) { return k == 0 ? p.x : (k == 1 ? p.y : p.z); };
  for (int k = 0; k < 3; ++k)
    for (int side = 0; side < 2; ++side) {
      // Keep coord >= l (side 0) or coord <= h (side 1).
      auto inside = [&](D3 p) { return side == 0 ? coord(p, k) >= l[k] : coord(p, k) <= h[k]; };
      const double bound = side == 0 ? l[k] : h[k];
      std::vector<D3> out;
      for (std::size_t i = 0; i < poly.size(); ++i) {
        const D3 p = poly[i], q = poly[(i + 1) % poly.size()];
        const bool pi = inside(p), qi = inside(q);
        if (pi) out.push_back(p);
        if (pi != qi) {
          const double t = (bound - coord(p, k)) / (coord(q, k) - coord(p, k));
          D3 x = p + (q - p) * t;
          if (k == 0) x.x = bound; else if (k == 1) x.y = bound; else x.z = bound;
          out.push_back(x);
        }
      }
      poly = out;
      if (poly.empty()) return false;
    }
  return true;
}

double segment_segment_distance(D3 p1, D3 q1, D3 p2, D3 q2) {
  const D3 d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = dot(d1, d1), e = dot(d2, d2), f = dot(d2, r);
  double s, t;
  if (a <= 0 && e <= 0) return dist(p1, p2);
  if (a <= 0) {
    s = 0;
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = dot(d1, r);
    if (e <= 0) {
      t = 0;
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = dot(d1, d2), denom = a * e - b * b;
      s = denom != 0 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return dist(p1 + d1 * s, p2 + d2 * t);
}

}  // namespace mq::ref
