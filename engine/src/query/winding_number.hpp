#pragma once
// The generalized winding number of a triangle mesh at a point (Jacobson, Kavan, Sorkine-Hornung 2013, "Robust
// Inside-Outside Segmentation using Generalized Winding Numbers"): the sum of the signed solid angles subtended
// by the triangles, divided by 4 pi. For a closed, consistently oriented (outward) mesh it is 1 inside and 0
// outside (an integer, up to rounding); for open or non-manifold meshes it varies smoothly and thresholding at 1/2
// still gives a sensible inside. On the surface itself it is ill-defined (about 1/2).
#include "meshquery/mesh.hpp"

namespace mq::detail {

/// Signed solid angle (steradians, in (-2 pi, 2 pi]) of triangle t seen from p, positive when p is on the side
/// opposite its normal (v1 - v0) x (v2 - v0); by Van Oosterom and Strackee 1983 in double (see below).
double solid_angle(Vec3 p, const Triangle& t);

/// Winding number of `mesh` at p, summed in double over every finite triangle (O(triangles), parallel over
/// fixed chunks with an ordered reduction, so the result does not depend on the thread count). Solid angles by
/// Van Oosterom and Strackee 1983: tan(omega/2) = det(a, b, c) / (|a||b||c| + (a.b)|c| + (b.c)|a| + (c.a)|b|),
/// with a, b, c the corners relative to p; p on a corner gives 0 for that triangle (never NaN).
/// Precondition: p finite.
double winding_number(const Mesh& mesh, Vec3 p);

}  // namespace mq::detail
