#pragma once
/// \file geometry.hpp
/// Exact float32 geometry primitives: closest points, ray intersections and intersection tests. Inputs are float32;
/// where rounding could change a decision (which side, which region, inside or not) the computation is carried out
/// in double internally, so results do not overflow for any finite float input and never contain NaN. Each
/// function states its tolerance. NaN/inf inputs give "no hit" / "no intersection" or a NaN-free result as stated.
#include <cstdint>

#include "meshquery/types.hpp"

namespace mq {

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

/// Watertight ray/triangle intersection (Woop, Benthin, Wald 2013): a ray crossing an edge or vertex shared by
/// triangles hits at least one of them (both may report it); triangles with zero projected area (in particular any
/// triangle with two coincident vertices) never hit; front and back faces both hit. The inside/outside decision is
/// exact for the rounded ray-frame coordinates; t, u, v are within a few ulp of the exact values for the rounded
/// frame (relative to max(|v_i - origin|) / |direction| for t). Hits exactly at tmin or tmax count.
RayHit intersect_ray_triangle(const Ray& ray, Vec3 v0, Vec3 v1, Vec3 v2);

/// The parameter interval [tnear, tfar] in which a ray is inside a box, clipped to [tmin, tmax].
struct RayInterval {
  float tnear = inf, tfar = -inf;
  bool hit = false;  ///< false: the ray misses the box within [tmin, tmax] (then tnear > tfar)
};

/// Slab test (Kay & Kajiya 1986). Boxes are closed: a ray touching a face, edge or corner hits. Zero direction
/// components are handled exactly (the ray is inside that slab iff its origin coordinate is in [lo, hi]); NaN/inf
/// rays and empty or NaN boxes miss. tnear/tfar are rounded float values (about 1 ulp of |lo - origin| / |d|); a
/// conservative caller widens them by a relative 2^-20 (see Scene's bbox structure).
RayInterval intersect_ray_aabb(const Ray& ray, const Aabb& box);

// ---------------------------------------------------------------------------------------------------------------
// Closest points. Results are rounded once from a double computation: the returned point is within 1 ulp (per
// coordinate) of the exact closest point of the float inputs, and `distance` within 1 ulp of |p - point|.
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

}  // namespace mq
