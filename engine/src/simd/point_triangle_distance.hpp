#pragma once
// Squared distance from one point to all W triangles of a leaf block at once (SoA, one lane per triangle).
// Robust by construction rather than by region case analysis: the distance is the minimum of the distances to the
// three edge segments, unless the point projects inside a non-degenerate triangle, where it is the distance to the
// plane. A zero-length edge degenerates to its endpoint and a zero-area triangle (coincident or collinear corners)
// to its edges, so there is no 0/0 anywhere (the textbook region method of Ericson, Real-Time Collision Detection
// 5.1.5, divides by zero on exactly these inputs). Finite input gives a finite or +inf result; NaN only when
// squares overflow float (coordinates beyond ~1e19): callers treat NaN lanes as "maybe closer".
// This is a filter: callers decide with the scalar reference (geometry.hpp), so its rounding only needs to stay
// within the traversal's slack.
#include "bvh/triangle_block.hpp"
#include "meshquery/types.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {

namespace lanes {
/// Squared distance from d = p - a to the segment a + t e, t in [0, 1] (a zero-length segment is its endpoint).
template <int W>
inline simd::vfloat<W> segment_distance2(const simd::vfloat<W>& dx, const simd::vfloat<W>& dy,
                                         const simd::vfloat<W>& dz, const simd::vfloat<W>& ex,
                                         const simd::vfloat<W>& ey, const simd::vfloat<W>& ez) {
  using V = simd::vfloat<W>;
  const V zero(0.0f), one(1.0f);
  const V ee = ex * ex + ey * ey + ez * ez;
  const V de = dx * ex + dy * ey + dz * ez;
  const V t = simd::select<W>(ee > zero, simd::min<W>(simd::max<W>(de / ee, zero), one), zero);
  const V rx = dx - t * ex, ry = dy - t * ey, rz = dz - t * ez;
  return rx * rx + ry * ry + rz * rz;
}
}  // namespace lanes

/// Lane i: squared distance from p to triangle i of the block (padding lanes: their copied lane-0 triangle).
template <int W>
inline simd::vfloat<W> point_triangle_distance2(const TriangleBlock<W>& b, Vec3 p) {
  using V = simd::vfloat<W>;
  using simd::load;
  const V px(p.x), py(p.y), pz(p.z), zero(0.0f), one(1.0f);
  const V ax = load<W>(b.v0_x), ay = load<W>(b.v0_y), az = load<W>(b.v0_z);
  const V bx = load<W>(b.v1_x), by = load<W>(b.v1_y), bz = load<W>(b.v1_z);
  const V cx = load<W>(b.v2_x), cy = load<W>(b.v2_y), cz = load<W>(b.v2_z);
  const V abx = bx - ax, aby = by - ay, abz = bz - az;
  const V bcx = cx - bx, bcy = cy - by, bcz = cz - bz;
  const V cax = ax - cx, cay = ay - cy, caz = az - cz;
  const V apx = px - ax, apy = py - ay, apz = pz - az;
  const V bpx = px - bx, bpy = py - by, bpz = pz - bz;
  const V cpx = px - cx, cpy = py - cy, cpz = pz - cz;
  // The three edges.
  const V e = simd::min<W>(simd::min<W>(lanes::segment_distance2<W>(apx, apy, apz, abx, aby, abz),
                                        lanes::segment_distance2<W>(bpx, bpy, bpz, bcx, bcy, bcz)),
                           lanes::segment_distance2<W>(cpx, cpy, cpz, cax, cay, caz));
  // The plane, where p projects inside: n = ab x ac; inside <=> p is left of all three edges about n.
  const V nx = abz * cay - aby * caz, ny = abx * caz - abz * cax, nz = aby * cax - abx * cay;
  const V nn = nx * nx + ny * ny + nz * nz;
  const V s1 = nx * (aby * apz - abz * apy) + ny * (abz * apx - abx * apz) + nz * (abx * apy - aby * apx);
  const V s2 = nx * (bcy * bpz - bcz * bpy) + ny * (bcz * bpx - bcx * bpz) + nz * (bcx * bpy - bcy * bpx);
  const V s3 = nx * (cay * cpz - caz * cpy) + ny * (caz * cpx - cax * cpz) + nz * (cax * cpy - cay * cpx);
  const V pn = apx * nx + apy * ny + apz * nz;
  const auto inside = (nn > zero) & (s1 >= zero) & (s2 >= zero) & (s3 >= zero);
  const V plane = (pn * pn) / simd::select<W>(inside, nn, one);
  return simd::select<W>(inside, simd::min<W>(plane, e), e);
}

}  // namespace mq::detail
