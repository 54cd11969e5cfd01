// Exact segment/segment, segment/triangle and triangle/triangle tests on orientation predicates.
//
// Everything here is a closed-set test decided only by signs of exact determinants, so the answers are the true
// answers for the float inputs and cannot depend on argument order. The structure:
//   2D segments: the classic orientation test plus collinear on-segment checks.
//   3D segments: coplanar (orient3d == 0) and intersecting in all three coordinate projections (for coplanar
//                segments some projection is injective on their plane, and none loses an intersection).
//   segment/triangle: the segment reaches the plane (orient3d signs) and the line passes inside the three edges
//                (signs of orient3d(s, e, edge)); coplanar segments go to 2D in an injective projection;
//                degenerate triangles are the union of their edges.
//   triangle/triangle: plane-side rejection both ways, then the six edge/triangle tests.
#include "math/predicates.hpp"
#include "meshquery/geometry.hpp"

namespace mq {
namespace {

using detail::orient2d;
using detail::orient3d;
using detail::Point2;
using detail::project;

bool between(float a, float b, float x) { return (a <= x && x <= b) || (b <= x && x <= a); }

/// p on the closed segment [a, b], given that a, b, p are collinear.
bool on_collinear_segment(Point2 a, Point2 b, Point2 p) { return between(a.x, b.x, p.x) && between(a.y, b.y, p.y); }

bool opposite(int s, int t) { return (s > 0 && t < 0) || (s < 0 && t > 0); }

bool segments_intersect_2d(Point2 a, Point2 b, Point2 c, Point2 d) {
  const int o1 = orient2d(a, b, c), o2 = orient2d(a, b, d), o3 = orient2d(c, d, a), o4 = orient2d(c, d, b);
  if (opposite(o1, o2) && opposite(o3, o4)) return true;
  return (o1 == 0 && on_collinear_segment(a, b, c)) || (o2 == 0 && on_collinear_segment(a, b, d)) ||
         (o3 == 0 && on_collinear_segment(c, d, a)) || (o4 == 0 && on_collinear_segment(c, d, b));
}

bool segments_intersect_3d(Vec3 a, Vec3 b, Vec3 c, Vec3 d) {
  if (orient3d(a, b, c, d) != 0) return false;
  for (int drop = 0; drop < 3; ++drop)
    if (!segments_intersect_2d(project(a, drop), project(b, drop), project(c, drop), project(d, drop))) return false;
  return true;
}

/// The axis whose projection keeps the (non-degenerate) triangle non-degenerate: injective on its plane.
int injective_projection(Vec3 a, Vec3 b, Vec3 c) {
  for (int drop = 2; drop >= 0; --drop)
    if (orient2d(project(a, drop), project(b, drop), project(c, drop)) != 0) return drop;
  return -1;  // degenerate: collinear corners
}

bool point_in_triangle_2d(Point2 p, Point2 a, Point2 b, Point2 c) {
  const int area = orient2d(a, b, c);
  return orient2d(a, b, p) * area >= 0 && orient2d(b, c, p) * area >= 0 && orient2d(c, a, p) * area >= 0;
}

/// Segment [s, e] vs the proper triangle abc; `os`, `oe` = orient3d(a, b, c, s / e).
bool segment_vs_proper_triangle(Vec3 s, Vec3 e, Vec3 a, Vec3 b, Vec3 c, int os, int oe, int drop) {
  if ((os > 0 && oe > 0) || (os < 0 && oe < 0)) return false;  // strictly on one side
  if (os == 0 && oe == 0) {                                    // coplanar: 2D in an injective projection
    const Point2 S = project(s, drop), E = project(e, drop), A = project(a, drop), B = project(b, drop),
                 C = project(c, drop);
    return point_in_triangle_2d(S, A, B, C) || point_in_triangle_2d(E, A, B, C) ||
           segments_intersect_2d(S, E, A, B) || segments_intersect_2d(S, E, B, C) ||
           segments_intersect_2d(S, E, C, A);
  }
  // The segment meets the plane in one point; it is in the triangle iff the line passes inside all three edges.
  const int v0 = orient3d(s, e, a, b), v1 = orient3d(s, e, b, c), v2 = orient3d(s, e, c, a);
  return !(opposite(v0, v1) || opposite(v1, v2) || opposite(v2, v0));
}

bool segment_vs_triangle(Vec3 s, Vec3 e, Vec3 a, Vec3 b, Vec3 c) {
  const int drop = injective_projection(a, b, c);
  if (drop < 0)  // degenerate triangle: the union of its edges
    return segments_intersect_3d(s, e, a, b) || segments_intersect_3d(s, e, b, c) ||
           segments_intersect_3d(s, e, c, a);
  return segment_vs_proper_triangle(s, e, a, b, c, orient3d(a, b, c, s), orient3d(a, b, c, e), drop);
}

bool all_finite(std::initializer_list<Vec3> points) {
  for (const Vec3& p : points)
    if (!is_finite(p)) return false;
  return true;
}

}  // namespace

bool segments_intersect(Vec2 a, Vec2 b, Vec2 c, Vec2 d) {
  for (Vec2 p : {a, b, c, d})
    if (!is_finite(Vec3{p.x, p.y, 0.0f})) return false;
  return segments_intersect_2d({a.x, a.y}, {b.x, b.y}, {c.x, c.y}, {d.x, d.y});
}

bool segments_intersect(Vec3 a, Vec3 b, Vec3 c, Vec3 d) {
  return all_finite({a, b, c, d}) && segments_intersect_3d(a, b, c, d);
}

bool segment_intersects_triangle(Vec3 s, Vec3 e, Vec3 a, Vec3 b, Vec3 c) {
  return all_finite({s, e, a, b, c}) && segment_vs_triangle(s, e, a, b, c);
}

bool triangles_intersect(Vec3 a0, Vec3 a1, Vec3 a2, Vec3 b0, Vec3 b1, Vec3 b2) {
  if (!all_finite({a0, a1, a2, b0, b1, b2})) return false;
  const int da = injective_projection(a0, a1, a2), db = injective_projection(b0, b1, b2);
  // Plane-side rejection (the common case): all of one triangle strictly on one side of the other's plane.
  int sa[3] = {0, 0, 0}, sb[3] = {0, 0, 0};  // sides of a's corners w.r.t. plane b, and of b's w.r.t. plane a
  if (db >= 0) {
    sa[0] = orient3d(b0, b1, b2, a0), sa[1] = orient3d(b0, b1, b2, a1), sa[2] = orient3d(b0, b1, b2, a2);
    if (sa[0] == sa[1] && sa[1] == sa[2] && sa[0] != 0) return false;
  }
  if (da >= 0) {
    sb[0] = orient3d(a0, a1, a2, b0), sb[1] = orient3d(a0, a1, a2, b1), sb[2] = orient3d(a0, a1, a2, b2);
    if (sb[0] == sb[1] && sb[1] == sb[2] && sb[0] != 0) return false;
  }
  // Edges of a against triangle b, then edges of b against triangle a.
  const Vec3 A[3] = {a0, a1, a2}, B[3] = {b0, b1, b2};
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3;
    const bool hit_b = db >= 0 ? segment_vs_proper_triangle(A[i], A[j], b0, b1, b2, sa[i], sa[j], db)
                               : segment_vs_triangle(A[i], A[j], b0, b1, b2);
    if (hit_b) return true;
  }
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3;
    const bool hit_a = da >= 0 ? segment_vs_proper_triangle(B[i], B[j], a0, a1, a2, sb[i], sb[j], da)
                               : segment_vs_triangle(B[i], B[j], a0, a1, a2);
    if (hit_a) return true;
  }
  return false;
}

}  // namespace mq
