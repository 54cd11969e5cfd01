// Closest point on a triangle, robust for degenerate triangles.
//
// The textbook region method (Ericson, Real-Time Collision Detection, 5.1.5) divides by the triangle's squared
// area terms and returns NaN for a = b, and wrong points for collinear corners. We instead take
//   (0) a corner v when p lies in its vertex region, (p - v).(w - v) <= 0 for both other corners w: then every
//       point q = v + s (w1 - v) + t (w2 - v) (s, t >= 0) of the triangle has |p - q|^2 >= |p - v|^2, so v is a
//       closest point of any triangle, degenerate or not (no division; corners tried in the order a, b, c);
//   else the best of
//   (1) the orthogonal projection onto the plane, used only when it falls inside the triangle and the plane is
//       well defined (|n| > 1e-8 |ab| |ac|: below that the triangle is thinner than float resolution and the
//       edges are exact enough), and
//   (2) the closest points on the three edges (always well defined; a zero-length edge is its endpoint).
// For a proper triangle this is the true closest point (the solid triangle is its interior plus its boundary);
// for a degenerate one it is the closest point on the union of its edges. Everything is done in double relative
// to corner a, so no finite float input overflows.
#include <cmath>

#include "math/closest_triangle.hpp"
#include "math/dvec3.hpp"
#include "meshquery/geometry.hpp"

namespace mq {
namespace detail {

TrianglePointD closest_point_on_triangle_d(DVec3 p, DVec3 a, DVec3 b, DVec3 c) {
  const DVec3 ab = b - a, ac = c - a, ap = p - a;
  TrianglePointD best;

  // (0) Vertex regions. Cheap, and the common case of a closest-point query: the ~6 triangles around a closest
  // vertex all have to be decided exactly (ties), and each is decided here.
  auto corner = [&](DVec3 v, double u, double w) {
    const DVec3 d = p - v;
    return TrianglePointD{v, u, w, dot(d, d)};
  };
  if (dot(ap, ab) <= 0.0 && dot(ap, ac) <= 0.0) return corner(a, 0.0, 0.0);
  const DVec3 bc = c - b, bp = p - b;
  if (dot(bp, ab) >= 0.0 && dot(bp, bc) <= 0.0) return corner(b, 1.0, 0.0);
  const DVec3 cp = p - c;
  if (dot(cp, ac) >= 0.0 && dot(cp, bc) >= 0.0) return corner(c, 0.0, 1.0);

  // (1) Interior projection.
  const DVec3 n = cross(ab, ac);
  const double nn = dot(n, n);
  if (nn > 1e-16 * dot(ab, ab) * dot(ac, ac)) {
    const double beta = dot(cross(ap, ac), n) / nn;
    const double gamma = dot(cross(ab, ap), n) / nn;
    if (beta >= 0.0 && gamma >= 0.0 && beta + gamma <= 1.0) {
      best.point = a + ab * beta + ac * gamma;
      best.u = beta;
      best.v = gamma;
      const DVec3 d = p - best.point;
      best.dist2 = dot(d, d);
      return best;
    }
  }

  // (2) The three edges; keep the nearest (ties: the first of ab, ac, bc).
  auto consider = [&](DVec3 q, double u, double v) {
    const DVec3 d = p - q;
    const double d2 = dot(d, d);
    if (d2 < best.dist2) best = {q, u, v, d2};
  };
  const double tab = segment_parameter(p, a, b);
  consider(lerp(a, b, tab), tab, 0.0);
  const double tac = segment_parameter(p, a, c);
  consider(lerp(a, c, tac), 0.0, tac);
  const double tbc = segment_parameter(p, b, c);
  consider(lerp(b, c, tbc), 1.0 - tbc, tbc);
  return best;
}

}  // namespace detail

TrianglePoint closest_point_on_triangle(Vec3 p, Vec3 a, Vec3 b, Vec3 c) {
  TrianglePoint out;  // non-finite input: point (0,0,0), distance +inf
  if (!is_finite(p) || !is_finite(a) || !is_finite(b) || !is_finite(c)) return out;
  const detail::TrianglePointD r =
      detail::closest_point_on_triangle_d(detail::DVec3(p), detail::DVec3(a), detail::DVec3(b), detail::DVec3(c));
  out.point = detail::to_float(r.point);
  out.u = float(r.u);
  out.v = float(r.v);
  out.distance = float(std::sqrt(r.dist2));
  return out;
}

}  // namespace mq
