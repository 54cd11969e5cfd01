#pragma once
/// \file geometry.hpp
/// Exact float32 geometry primitives: closest points, ray intersections and intersection tests. Inputs are float32;
/// where rounding could change a decision (which side, which region, inside or not) the computation is carried out
/// in double internally, so results do not overflow for any finite float input and never contain NaN. Each
/// function states its tolerance. NaN/inf inputs give "no hit" / "no intersection" or a NaN-free result as stated.
#include <cstdint>

#include "meshquery/mesh.hpp"
#include "meshquery/types.hpp"

namespace mq {

/// A 2-component float32 vector (points and normals of the 2D primitives).
struct Vec2 {
  float x = 0, y = 0;
  friend constexpr Vec2 operator+(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
  friend constexpr Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
  friend constexpr Vec2 operator*(Vec2 a, float s) { return {a.x * s, a.y * s}; }
  friend constexpr bool operator==(Vec2 a, Vec2 b) = default;
};

// ---------------------------------------------------------------------------------------------------------------
// Rays: r(t) = origin + t * direction, t in [tmin, tmax] inclusive (see Ray). A ray with NaN/inf origin or
// direction, a zero direction, NaN in tmin/tmax or tmin > tmax never hits.
// ---------------------------------------------------------------------------------------------------------------

/// A hit of a ray on one primitive: P = (1-u-v)*v0 + u*v1 + v*v2 at parameter t (u = v = 0 for planes).
/// A miss has hit == false and t == +inf.
struct RayHit {
  float t = inf;
  float u = 0.0f, v = 0.0f;
  bool hit = false;
};

/// Watertight ray/triangle intersection (Woop, Benthin, Wald 2013; scalar reference in src/math/watertight.hpp):
/// a ray crossing an edge or vertex shared by triangles hits at least one of them (both may report it). Front and
/// back faces both hit. Hits exactly at tmin or tmax count; only finite t are reported.
/// Zero-area policy: a triangle whose projection along the ray has exactly zero signed area never hits; this
/// includes every triangle with two coincident corners and axis-aligned collinear ones. A triangle that is
/// collinear only up to float rounding is a (sub-ulp) sliver and may be hit by rays passing within rounding of it.
/// Tolerance: the inside/outside decision is exact for the ray-frame coordinates (vertices translated to the
/// origin and sheared, each rounded once); t is within ~2e-7 * max|v_i - origin| / (|d| cos theta) of the exact
/// value and u, v within ~2e-7 * cond / cos theta (theta: angle between d and the normal; cond = |e1||e2| / (2 area)),
/// the bounds tested against float64 on 1e5 random cases.
/// Secondary rays: a ray starting ON the triangle (e.g. at a computed hit point) with tmin = 0 may hit it again
/// at t within that rounding of 0 (measured: about half of such rays do, at t <= ~1e-4 * |v_i| / |d| for grazing
/// directions). Offset the origin along the normal or raise tmin; the engine does not guess an epsilon.
RayHit intersect_ray_triangle(const Ray& ray, Vec3 v0, Vec3 v1, Vec3 v2);

/// The parameter interval [tnear, tfar] in which a ray is inside a box, clipped to [tmin, tmax].
struct RayInterval {
  float tnear = inf, tfar = -inf;
  bool hit = false;  ///< false: the ray misses the box within [tmin, tmax] (then tnear > tfar)
};

/// Slab test (Kay & Kajiya 1986). Boxes are closed: a ray touching a face, edge or corner hits. Zero direction
/// components are handled exactly (the ray is inside that slab iff its origin coordinate is in [lo, hi]); NaN/inf
/// rays and empty or NaN boxes miss. Tolerance: tnear/tfar are each one float division (lo - o)/d with a rounded
/// numerator, so within ~1 ulp of |lo - o| / |d|; the hit decision is exact for those rounded values, so a caller
/// that must be conservative widens the interval (the bbox structure pads the box and widens by 2^-16).
RayInterval intersect_ray_aabb(const Ray& ray, const Aabb& box);

/// Ray/plane {x : dot(n, x) = c}: t = (c - dot(n, o)) / dot(n, d), computed in double and rounded once (t within
/// ~1 ulp of the exact value for the float inputs, barring cancellation in c - dot(n, o)). n need not be unit
/// length. A ray parallel to the plane (dot(n, d) evaluates to 0 in double, exactly 0 for axis-aligned cases),
/// including one lying in it, does not hit; nor does a zero or non-finite n or c. u = v = 0.
RayHit intersect_ray_plane(const Ray& ray, Vec3 n, float c);

// ---------------------------------------------------------------------------------------------------------------
// Closest points. Results are computed in double and rounded once: the returned point is within a few ulp (per
// coordinate, relative to its magnitude) of the exact closest point of the float inputs, and `distance` within a
// few ulp of the exact distance (tested against float64 references: <= 4e-7 absolute for unit-size inputs).
// ---------------------------------------------------------------------------------------------------------------

/// The closest point on a triangle: point = (1-u-v)*a + u*b + v*c, at Euclidean `distance` from the query.
struct TrianglePoint {
  Vec3 point;
  float u = 0.0f, v = 0.0f;
  float distance = inf;
};

/// Closest point to p on the (closed, solid) triangle abc. Robust for every finite triangle: degenerate triangles
/// behave as the union of their edges (a = b gives the segment ac; collinear corners give the longest edge), so
/// a = b = (0,0,0), c = (1,0,0), p = (0.5,1,0) gives (0.5,0,0). Computed in double: finite for all finite float
/// inputs (coordinates up to FLT_MAX; only `distance` may round to +inf when it exceeds FLT_MAX). Any NaN/inf input
/// gives point = (0,0,0), u = v = 0, distance = +inf (never NaN).
TrianglePoint closest_point_on_triangle(Vec3 p, Vec3 a, Vec3 b, Vec3 c);

/// Brute-force closest point on a whole mesh: every finite triangle (triangles with NaN/inf corners are skipped),
/// within max_dist (inclusive). The smallest distance wins (compared in double), ties go to the lowest prim id;
/// the tolerance is closest_point_on_triangle's. Not found (prim == invalid_prim): empty mesh, no triangle within
/// max_dist, non-finite p, negative or NaN max_dist. O(N): the oracle for the accelerated structures.
ClosestPoint closest_point_on_mesh(const Mesh& mesh, Vec3 p, float max_dist = inf);

/// Closest point to p on the single point q: q itself (exact). Provided for completeness of the family.
constexpr Vec3 closest_point_on_point(Vec3 /*p*/, Vec3 q) { return q; }

/// Closest point on the plane {x : dot(n, x) = c}: Q = P + (c - dot(n, P)) n / |n|^2 (= the textbook formula for a
/// unit n). Computed in double, rounded once: within a few ulp per coordinate. A zero or non-finite n, c or p
/// returns p unchanged.
Vec3 closest_point_on_plane(Vec3 p, Vec3 n, float c);
/// Closest point on the 2D line {x : dot(n, x) = c}; same formula and tolerance as the 3D plane.
Vec2 closest_point_on_line(Vec2 p, Vec2 n, float c);
/// Closest point on the infinite 3D line through `point` along `direction` (any nonzero length). Computed in
/// double, rounded once. A zero or non-finite direction returns `point`.
Vec3 closest_point_on_line(Vec3 p, Vec3 point, Vec3 direction);

/// The closest point on a segment: point = a + t (b - a), t in [0, 1].
struct SegmentPoint {
  Vec3 point;
  float t = 0.0f;
  float distance = inf;
};
/// Closest point on segment [a, b]: the projection onto the line, clamped to the nearer endpoint when it falls
/// outside. Computed in double, rounded once (point and t within a few ulp of the exact values). A zero-length
/// segment gives a (t = 0). Non-finite input gives point (0,0,0), t = 0, distance +inf.
SegmentPoint closest_point_on_segment(Vec3 p, Vec3 a, Vec3 b);
/// 2D closest point on segment [a, b] (same rules); returns the point.
Vec2 closest_point_on_segment(Vec2 p, Vec2 a, Vec2 b);

/// Closest point on the closed 2D triangle abc: p itself when inside (decided exactly: orientation predicates;
/// the boundary counts as inside), else the nearest point of the three edges (computed in double, rounded once).
/// Works for either winding and for degenerate triangles (then: the nearest edge point). Non-finite input
/// returns p.
Vec2 closest_point_on_triangle(Vec2 p, Vec2 a, Vec2 b, Vec2 c);

// ---------------------------------------------------------------------------------------------------------------
// Intersection tests. Everything is closed (boundaries count): touching counts as intersecting. "Exact" means
// decided with exact orientation predicates (Shewchuk 1997) on the float inputs: the answer is the mathematically
// correct one for those inputs, hence independent of argument order. NaN/inf input: false / "none".
// ---------------------------------------------------------------------------------------------------------------

/// True when |a - b| <= tolerance (Euclidean, computed in double; tolerance >= 0, 0 = bitwise-equal values).
bool points_coincide(Vec3 a, Vec3 b, float tolerance);
/// True when p is within `tolerance` of the infinite line through `point` along `direction` (distance computed in
/// double). A zero direction degenerates to points_coincide(p, point, tolerance).
bool point_on_line(Vec3 p, Vec3 point, Vec3 direction, float tolerance);
/// True when p is within `tolerance` of the segment [a, b] (distance computed in double).
bool point_on_segment(Vec3 p, Vec3 a, Vec3 b, float tolerance);

/// How two 2D lines relate.
enum class LineRelation : std::uint8_t {
  intersecting,  ///< exactly one common point
  parallel,      ///< no common point
  coincident,    ///< the same line
  invalid,       ///< a zero or non-finite normal, or a non-finite c
};
/// Result of line_line_2d: `point` is set only for `intersecting`.
struct LineIntersection2 {
  LineRelation relation = LineRelation::invalid;
  Vec2 point;
};
/// Intersection of the 2D lines {dot(n1, x) = c1} and {dot(n2, x) = c2}, by solving the 2x2 system (Cramer's rule
/// in double, point rounded once). Parallel/coincident are decided exactly (det = n1 x n2 == 0, and proportional
/// right-hand sides), so nearly parallel lines report an intersection, possibly far away (it may overflow to inf
/// coordinates only when the true point is beyond FLT_MAX).
LineIntersection2 line_line_2d(Vec2 n1, float c1, Vec2 n2, float c2);

/// True when the closed 2D segments [a, b] and [c, d] share a point. Exact; zero-length segments are points.
bool segments_intersect(Vec2 a, Vec2 b, Vec2 c, Vec2 d);
/// True when the closed 3D segments [a, b] and [c, d] share a point. Exact (coplanarity and crossing decided by
/// orientation predicates): skew segments, however close, do not intersect.
bool segments_intersect(Vec3 a, Vec3 b, Vec3 c, Vec3 d);

/// True when the closed segment [s, e] and the closed (solid) triangle abc share a point. Exact; handles coplanar
/// segments and degenerate triangles (then: the union of its edges) and zero-length segments.
bool segment_intersects_triangle(Vec3 s, Vec3 e, Vec3 a, Vec3 b, Vec3 c);

/// True when the closed (solid) triangles (a0, a1, a2) and (b0, b1, b2) share a point. Policy: triangles that only
/// touch -- at a vertex, along an edge, a vertex on the other's face -- INTERSECT. Exact: the same answer for all
/// 36 vertex orderings and for swapping the two triangles. Coplanar pairs (overlapping, nested, touching, disjoint)
/// and degenerate triangles (segments, points) are handled. Method: reject when one triangle lies strictly on one
/// side of the other's plane, then edge/triangle tests (the intersection of two triangles, when not empty,
/// contains a point of an edge of one of them -- the endpoints of the interval of Moller 1997 and
/// Guigue-Devillers 2003), all on exact predicates.
bool triangles_intersect(Vec3 a0, Vec3 a1, Vec3 a2, Vec3 b0, Vec3 b1, Vec3 b2);

/// Separating-axis overlap test of the closed triangle abc and the closed box (Akenine-Moller 2001, "Fast 3D
/// Triangle-Box Overlap Testing"; 13 axes). Computed in double; conservative: a triangle touching or overlapping
/// the box always reports true, one separated by less than ~1e-12 of the coordinate magnitudes may too. Empty or
/// NaN boxes and non-finite triangles give false.
bool triangle_overlaps_aabb(Vec3 a, Vec3 b, Vec3 c, const Aabb& box);

}  // namespace mq
