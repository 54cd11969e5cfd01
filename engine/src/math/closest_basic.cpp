// Closest points on planes, lines, segments and 2D triangles; point-on-x tests. All in double, rounded once.
#include <cmath>

#include "math/dvec3.hpp"
#include "math/predicates.hpp"
#include "meshquery/geometry.hpp"

namespace mq {
namespace {

using detail::DVec3;

bool finite2(Vec2 v) { return std::isfinite(v.x) && std::isfinite(v.y); }

/// Squared distance from p to segment [a, b] and the parameter, in double (2D points embedded with z = 0).
double segment_dist2(DVec3 p, DVec3 a, DVec3 b, double& t) {
  t = detail::segment_parameter(p, a, b);
  const DVec3 d = p - detail::lerp(a, b, t);
  return detail::dot(d, d);
}

DVec3 d2(Vec2 v) { return {v.x, v.y, 0.0}; }
Vec2 to_vec2(DVec3 v) { return {float(v.x), float(v.y)}; }

}  // namespace

Vec3 closest_point_on_plane(Vec3 p, Vec3 n, float c) {
  const DVec3 nd(n), pd(p);
  const double nn = detail::dot(nd, nd);
  if (!is_finite(p) || !is_finite(n) || !std::isfinite(c) || !(nn > 0.0)) return p;
  return detail::to_float(pd + nd * ((double(c) - detail::dot(nd, pd)) / nn));
}

Vec2 closest_point_on_line(Vec2 p, Vec2 n, float c) {
  const Vec3 q = closest_point_on_plane({p.x, p.y, 0.0f}, {n.x, n.y, 0.0f}, c);
  return {q.x, q.y};
}

Vec3 closest_point_on_line(Vec3 p, Vec3 point, Vec3 direction) {
  const DVec3 d(direction), o(point);
  const double dd = detail::dot(d, d);
  if (!is_finite(p) || !is_finite(point) || !is_finite(direction) || !(dd > 0.0)) return point;
  return detail::to_float(o + d * (detail::dot(DVec3(p) - o, d) / dd));
}

SegmentPoint closest_point_on_segment(Vec3 p, Vec3 a, Vec3 b) {
  SegmentPoint out;
  if (!is_finite(p) || !is_finite(a) || !is_finite(b)) return out;
  double t;
  const double d2v = segment_dist2(DVec3(p), DVec3(a), DVec3(b), t);
  out.point = detail::to_float(detail::lerp(DVec3(a), DVec3(b), t));
  out.t = float(t);
  out.distance = float(std::sqrt(d2v));
  return out;
}

Vec2 closest_point_on_segment(Vec2 p, Vec2 a, Vec2 b) {
  if (!finite2(p) || !finite2(a) || !finite2(b)) return {};
  const double t = detail::segment_parameter(d2(p), d2(a), d2(b));
  return to_vec2(detail::lerp(d2(a), d2(b), t));
}

Vec2 closest_point_on_triangle(Vec2 p, Vec2 a, Vec2 b, Vec2 c) {
  if (!finite2(p) || !finite2(a) || !finite2(b) || !finite2(c)) return p;
  using detail::Point2;
  const Point2 P{p.x, p.y}, A{a.x, a.y}, B{b.x, b.y}, C{c.x, c.y};
  const int o0 = detail::orient2d(A, B, P), o1 = detail::orient2d(B, C, P), o2 = detail::orient2d(C, A, P);
  const int area = detail::orient2d(A, B, C);
  // Inside (boundary included) a proper triangle: no edge sees p on the opposite side to the winding.
  if (area != 0 && o0 * area >= 0 && o1 * area >= 0 && o2 * area >= 0) return p;
  double best = INFINITY, t;
  DVec3 q;
  const DVec3 pd = d2(p), ad = d2(a), bd = d2(b), cd = d2(c);
  for (const auto& [u, v] : {std::pair{ad, bd}, std::pair{bd, cd}, std::pair{cd, ad}}) {
    const double dist2 = segment_dist2(pd, u, v, t);
    if (dist2 < best) {
      best = dist2;
      q = detail::lerp(u, v, t);
    }
  }
  return to_vec2(q);
}

bool points_coincide(Vec3 a, Vec3 b, float tolerance) {
  if (!is_finite(a) || !is_finite(b) || !(tolerance >= 0.0f)) return false;
  const DVec3 d = DVec3(a) - DVec3(b);
  return std::sqrt(detail::dot(d, d)) <= double(tolerance);
}

bool point_on_line(Vec3 p, Vec3 point, Vec3 direction, float tolerance) {
  if (!is_finite(p) || !is_finite(point) || !is_finite(direction) || !(tolerance >= 0.0f)) return false;
  const DVec3 d(direction), ap = DVec3(p) - DVec3(point);
  const double dd = detail::dot(d, d);
  if (!(dd > 0.0)) return points_coincide(p, point, tolerance);
  const DVec3 perp = ap - d * (detail::dot(ap, d) / dd);
  return std::sqrt(detail::dot(perp, perp)) <= double(tolerance);
}

bool point_on_segment(Vec3 p, Vec3 a, Vec3 b, float tolerance) {
  if (!is_finite(p) || !is_finite(a) || !is_finite(b) || !(tolerance >= 0.0f)) return false;
  double t;
  return std::sqrt(segment_dist2(DVec3(p), DVec3(a), DVec3(b), t)) <= double(tolerance);
}

LineIntersection2 line_line_2d(Vec2 n1, float c1, Vec2 n2, float c2) {
  LineIntersection2 out;
  if (!finite2(n1) || !finite2(n2) || !std::isfinite(c1) || !std::isfinite(c2)) return out;
  if ((n1.x == 0.0f && n1.y == 0.0f) || (n2.x == 0.0f && n2.y == 0.0f)) return out;
  // Products of two floats are exact in double, so these differences have exact signs (and exact zeros).
  const double det = double(n1.x) * n2.y - double(n1.y) * n2.x;
  if (det == 0.0) {
    // Parallel normals: the same line iff (n1, c1) and (n2, c2) are proportional.
    const bool same = double(n1.x) * c2 - double(n2.x) * c1 == 0.0 && double(n1.y) * c2 - double(n2.y) * c1 == 0.0;
    out.relation = same ? LineRelation::coincident : LineRelation::parallel;
    return out;
  }
  out.relation = LineRelation::intersecting;
  out.point = {float((double(c1) * n2.y - double(c2) * n1.y) / det),
               float((double(n1.x) * c2 - double(n2.x) * c1) / det)};
  return out;
}

}  // namespace mq
