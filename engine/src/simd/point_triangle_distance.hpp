#pragma once
// Squared distance from one point to all W triangles of a leaf block at once (SoA, one lane per triangle).
// Robust by construction rather than by region case analysis: the distance is the minimum of the distances to the
// three edge segments, unless the point projects inside a non-degenerate triangle, where it is the distance to the
// plane. A zero-length edge degenerates to its endpoint and a zero-area triangle (coincident or collinear corners)
// to its edges, so there is no 0/0 anywhere (the textbook region method of Ericson, Real-Time Collision Detection
// 5.1.5, divides by zero on exactly these inputs). Finite input gives a finite or +inf result, never NaN, except
// when squares overflow float (coordinates beyond ~1e19), where lanes may be NaN: callers treat NaN as
// "maybe closer" and decide with the scalar reference.
// This is a filter: callers re-evaluate the few lanes that can improve their answer with the scalar reference,
// so its rounding only needs to stay within the traversal's slack.
#include "bvh/triangle_block.hpp"
#include "meshquery/types.hpp"

namespace mq::detail {

namespace lane {
inline float min_(float a, float b) { return a < b ? a : b; }
inline float clamp01(float t) { return t < 0.0f ? 0.0f : (t > 1.0f ? 1.0f : t); }

/// Squared distance from d = p - a to the segment a + t e, t in [0, 1] (a zero-length segment is its endpoint).
inline float segment_distance2(float dx, float dy, float dz, float ex, float ey, float ez) {
  float ee = ex * ex + ey * ey + ez * ez;
  float de = dx * ex + dy * ey + dz * ez;
  float t = ee > 0.0f ? clamp01(de / ee) : 0.0f;
  float rx = dx - t * ex, ry = dy - t * ey, rz = dz - t * ez;
  return rx * rx + ry * ry + rz * rz;
}
}  // namespace lane

template <int W>
inline void point_triangle_distance2(const TriangleBlock<W>& b, Vec3 p, float (&d2)[W]) {
  using namespace lane;
  for (int i = 0; i < W; ++i) {
    float abx = b.v1_x[i] - b.v0_x[i], aby = b.v1_y[i] - b.v0_y[i], abz = b.v1_z[i] - b.v0_z[i];
    float bcx = b.v2_x[i] - b.v1_x[i], bcy = b.v2_y[i] - b.v1_y[i], bcz = b.v2_z[i] - b.v1_z[i];
    float cax = b.v0_x[i] - b.v2_x[i], cay = b.v0_y[i] - b.v2_y[i], caz = b.v0_z[i] - b.v2_z[i];
    float apx = p.x - b.v0_x[i], apy = p.y - b.v0_y[i], apz = p.z - b.v0_z[i];
    float bpx = p.x - b.v1_x[i], bpy = p.y - b.v1_y[i], bpz = p.z - b.v1_z[i];
    float cpx = p.x - b.v2_x[i], cpy = p.y - b.v2_y[i], cpz = p.z - b.v2_z[i];
    // Edges.
    float e = min_(min_(segment_distance2(apx, apy, apz, abx, aby, abz), segment_distance2(bpx, bpy, bpz, bcx, bcy, bcz)),
                   segment_distance2(cpx, cpy, cpz, cax, cay, caz));
    // Plane, when p projects inside: n = ab x (-ca); p is inside when it is left of all three edges about n.
    float nx = aby * (-caz) - abz * (-cay), ny = abz * (-cax) - abx * (-caz), nz = abx * (-cay) - aby * (-cax);
    float nn = nx * nx + ny * ny + nz * nz;
    float s1 = nx * (aby * apz - abz * apy) + ny * (abz * apx - abx * apz) + nz * (abx * apy - aby * apx);
    float s2 = nx * (bcy * bpz - bcz * bpy) + ny * (bcz * bpx - bcx * bpz) + nz * (bcx * bpy - bcy * bpx);
    float s3 = nx * (cay * cpz - caz * cpy) + ny * (caz * cpx - cax * cpz) + nz * (cax * cpy - cay * cpx);
    float pn = apx * nx + apy * ny + apz * nz;
    bool inside = nn > 0.0f && s1 >= 0.0f && s2 >= 0.0f && s3 >= 0.0f;
    float plane = (pn * pn) / (inside ? nn : 1.0f);
    d2[i] = inside ? min_(plane, e) : e;
  }
}

}  // namespace mq::detail
