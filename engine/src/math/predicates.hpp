#pragma once
// Exact orientation predicates for float32 points (Shewchuk 1997, "Adaptive Precision Floating-Point Arithmetic
// and Fast Robust Geometric Predicates"): a double-precision evaluation with a forward error bound decides almost
// every case; when the bound cannot decide, the determinant is evaluated exactly with floating-point expansions.
// The SIGN is always exact, so every decision built on these predicates is a function of the input points alone
// (independent of vertex order) and degenerate cases (zero) are recognised exactly.
#include "meshquery/types.hpp"

namespace mq::detail {

/// A 2D point for the planar predicates.
struct Point2 {
  float x = 0, y = 0;
};

/// Sign (+1, 0, -1) of det[a - c; b - c]: +1 when a, b, c are counterclockwise, 0 when collinear. Exact.
int orient2d(Point2 a, Point2 b, Point2 c);

/// Sign (+1, 0, -1) of det[a - d; b - d; c - d]: 0 exactly when the four points are coplanar. Swapping any two
/// arguments flips the sign. Exact.
int orient3d(Vec3 a, Vec3 b, Vec3 c, Vec3 d);

/// The exact expansion evaluations alone (no filter): for tests of the fallback path.
int orient2d_exact(Point2 a, Point2 b, Point2 c);
int orient3d_exact(Vec3 a, Vec3 b, Vec3 c, Vec3 d);

/// Projection dropping axis `drop` (0, 1, 2): (y, z), (z, x) or (x, y). Keeps the handedness so orient2d of the
/// projection has the sign of the normal's `drop` component.
inline Point2 project(Vec3 p, int drop) {
  return drop == 0 ? Point2{p.y, p.z} : (drop == 1 ? Point2{p.z, p.x} : Point2{p.x, p.y});
}

}  // namespace mq::detail
