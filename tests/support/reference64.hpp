#pragma once
// Float64 reference implementations for the geometry tests: textbook algorithms in double, deliberately different
// from the engine's (Moller-Trumbore instead of the watertight test, Ericson's region method instead of
// projection + edges), valid on the non-degenerate random cases they are used for.
#include "meshquery/types.hpp"

namespace mq::ref {

struct D3 {
  double x = 0, y = 0, z = 0;
};
D3 d3(Vec3 v);
D3 operator+(D3 a, D3 b);
D3 operator-(D3 a, D3 b);
D3 operator*(D3 a, double s);
double dot(D3 a, D3 b);
D3 cross(D3 a, D3 b);
double norm(D3 a);
double dist(D3 a, D3 b);

/// Moller & Trumbore 1997 in double, two-sided. Returns false on a miss or a (near-)parallel ray.
bool ray_triangle(D3 o, D3 d, D3 a, D3 b, D3 c, double& t, double& u, double& v);

/// Ericson, Real-Time Collision Detection 5.1.5, in double (needs a non-degenerate triangle).
D3 closest_on_triangle(D3 p, D3 a, D3 b, D3 c, double& u, double& v);

/// Closest point on segment [a, b] in double.
D3 closest_on_segment(D3 p, D3 a, D3 b);

/// Slab test in double for a ray with all direction components nonzero; returns the unclipped [tnear, tfar].
bool ray_box(D3 o, D3 d, D3 lo, D3 hi, double& tnear, double& tfar);

/// Moller 1997 interval test in double for two triangles that are not coplanar (returns false for coplanar pairs:
/// callers use it only on general-position random pairs). Closed: touching counts.
bool triangles_intersect(D3 a0, D3 a1, D3 a2, D3 b0, D3 b1, D3 b2);

/// 2D triangle/triangle overlap in double for triangles in the plane z = 0 (x, y used): an edge pair crosses or a
/// corner of one lies in the other. Closed.
bool triangles_intersect_2d(D3 a0, D3 a1, D3 a2, D3 b0, D3 b1, D3 b2);

/// 2D closed segment intersection in double (x, y used).
bool segments_intersect_2d(D3 a, D3 b, D3 c, D3 d);

/// Triangle/box overlap by clipping the triangle to the six half-spaces (Sutherland-Hodgman) in double.
bool triangle_box(D3 a, D3 b, D3 c, D3 lo, D3 hi);

/// Distance between segments [a, b] and [c, d] in double (sampling-free: Ericson 5.1.9 with clamping).
double segment_segment_distance(D3 a, D3 b, D3 c, D3 d);

}  // namespace mq::ref
