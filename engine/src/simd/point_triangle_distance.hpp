#pragma once
// Squared distance from one point to all W triangles of a leaf block at once (SoA, one lane per triangle).
// Robust by construction rather than by region case analysis: the distance is the minimum of the distances to the
// three edge segments, unless the point projects inside a non-degenerate triangle, where it is the distance to the
// plane. A zero-length edge degenerates to its endpoint and a zero-area triangle (coincident or collinear corners)
// to its edges, so there is no 0/0 anywhere (the textbook region method of Ericson, Real-Time Collision Detection
// 5.1.5, divides by zero on exactly these inputs).
// Scale: the plane terms are of degree 4 to 6 in the coordinates (n = ab x ac, (p - a).n squared), which overflow
// float for triangles beyond ~1e6 across and underflow below ~1e-6: the inside test then failed and the kernel
// returned an edge distance far above the true one, so the BVH culled the right answer (found with 1e11-sized
// triangles). So each lane works on its edge and corner-to-point vectors scaled by the power of two that brings the
// largest of them to [1, 2): exact, so wherever the unscaled arithmetic stayed in range the result is bitwise the
// same, and everywhere else the rounding behaves as at unit scale. Finite input gives a finite or +inf result
// (+inf only when the squared distance itself exceeds float, distances beyond ~1.8e19).
// This is a filter: callers decide with the scalar reference (geometry.hpp), so its rounding only needs to stay
// within the traversal's slack.
#include <cfloat>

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

namespace lanes {
/// 2^-e for each lane, where 2^e <= m < 2^(e+1) (m >= 0 finite; m below the smallest normal float counts as it).
template <int W>
inline simd::vfloat<W> inverse_power_of_two(const simd::vfloat<W>& m) {
  using VI = simd::vint<W>;
  const VI e = (simd::as_int<W>(m) >> 23) & VI(0xFF);                // biased exponent (0 for zero and subnormals)
  const VI inv = xsimd::max(VI(254) - xsimd::max(e, VI(1)), VI(1));  // biased exponent of 2^-e, kept normal
  return simd::as_float<W>(inv << 23);
}
}  // namespace lanes

/// Lane i: squared distance from p to the bounding box of triangle i, the cheap first filter of a block (a fifth
/// of the work of point_triangle_distance2; armadillo, uniform points: it alone rejects 9 of the 22.5 blocks a
/// query reaches). The box is exact (min and max of the corners), so this rounds like the traversal's node test.
template <int W>
inline simd::vfloat<W> point_triangle_box_distance2(const TriangleBlock<W>& b, Vec3 p) {
  using V = simd::vfloat<W>;
  using simd::load;
  using simd::max;
  using simd::min;
  auto gap2 = [](const V& q, const V& a, const V& b, const V& c) {
    const V g = max<W>(max<W>(min<W>(min<W>(a, b), c) - q, q - max<W>(max<W>(a, b), c)), V(0.0f));
    return g * g;
  };
  return gap2(V(p.x), load<W>(b.v0_x), load<W>(b.v1_x), load<W>(b.v2_x)) +
         gap2(V(p.y), load<W>(b.v0_y), load<W>(b.v1_y), load<W>(b.v2_y)) +
         gap2(V(p.z), load<W>(b.v0_z), load<W>(b.v1_z), load<W>(b.v2_z));
}

namespace lanes {
/// The body of point_triangle_distance2 on one scale: the differences are multiplied by s first when Scaled.
/// Few vectors live at once, so little spills to the stack (16 AVX registers): the inside test is accumulated as one
/// mask and the edge distances as one minimum, edges ab and ac share the corner a (their side tests and segments
/// use ap), and edge bc's differences are formed from the block only once the others are done.
template <int W, bool Scaled>
inline simd::vfloat<W> triangle_distance2_at_scale(const TriangleBlock<W>& b, const simd::vfloat<W>& px,
                                                   const simd::vfloat<W>& py, const simd::vfloat<W>& pz,
                                                   simd::vfloat<W> abx, simd::vfloat<W> aby, simd::vfloat<W> abz,
                                                   simd::vfloat<W> acx, simd::vfloat<W> acy, simd::vfloat<W> acz,
                                                   simd::vfloat<W> apx, simd::vfloat<W> apy, simd::vfloat<W> apz,
                                                   const simd::vfloat<W>& s) {
  using V = simd::vfloat<W>;
  using simd::load;
  const V zero(0.0f), one(1.0f);
  if constexpr (Scaled) {
    abx = abx * s, aby = aby * s, abz = abz * s, acx = acx * s, acy = acy * s, acz = acz * s;
    apx = apx * s, apy = apy * s, apz = apz * s;
  }
  // The plane, where p projects inside: n = ab x ac; inside <=> p is on the inner side of all three edges about n.
  const V nx = aby * acz - abz * acy, ny = abz * acx - abx * acz, nz = abx * acy - aby * acx;
  const V nn = nx * nx + ny * ny + nz * nz;
  const V pn = apx * nx + apy * ny + apz * nz;
  // Edge ab: (ab x ap).n >= 0 inside.
  const V s1 = nx * (aby * apz - abz * apy) + ny * (abz * apx - abx * apz) + nz * (abx * apy - aby * apx);
  auto inside = (nn > zero) & (s1 >= zero);
  V e = segment_distance2<W>(apx, apy, apz, abx, aby, abz);
  // Edge ac: (ac x ap).n <= 0 inside (the edge runs c -> a about n).
  const V s3 = nx * (acy * apz - acz * apy) + ny * (acz * apx - acx * apz) + nz * (acx * apy - acy * apx);
  inside = inside & (s3 <= zero);
  e = simd::min<W>(e, segment_distance2<W>(apx, apy, apz, acx, acy, acz));
  // Edge bc.
  auto scaled = [&](const V& v) {
    if constexpr (Scaled) return v * s;
    return v;
  };
  const V bx = load<W>(b.v1_x), by = load<W>(b.v1_y), bz = load<W>(b.v1_z);
  const V bcx = scaled(load<W>(b.v2_x) - bx), bcy = scaled(load<W>(b.v2_y) - by), bcz = scaled(load<W>(b.v2_z) - bz);
  const V bpx = scaled(px - bx), bpy = scaled(py - by), bpz = scaled(pz - bz);
  const V s2 = nx * (bcy * bpz - bcz * bpy) + ny * (bcz * bpx - bcx * bpz) + nz * (bcx * bpy - bcy * bpx);
  inside = inside & (s2 >= zero);
  e = simd::min<W>(e, segment_distance2<W>(bpx, bpy, bpz, bcx, bcy, bcz));
  const V plane = (pn * pn) / simd::select<W>(inside, nn, one);
  const V d2 = simd::select<W>(inside, simd::min<W>(plane, e), e);
  // Thin triangles (sine of the angle at a below 1/16): n = ab x ac carries a relative error up to ~4 eps / sine, so
  // both the inside test and the plane distance may be off, and the result above could exceed the true distance by
  // up to ~sqrt(eps |ab| |ap|) (measured: 1800 ulp of the coordinates on slivers of relative height 1e-3..1e-6, above
  // the traversal's slack). For them also take a bound that needs no plane: every point of a triangle lies within
  // its inradius r = |n| / perimeter <= |n| / (2 max(|ab|, |ac|)) of an edge, so the distance is >= sqrt(e) - r
  // (|n| taken with its error bound). Exact for degenerate triangles up to that error; rare, so branched over.
  const V ee_ab = abx * abx + aby * aby + abz * abz, ee_ac = acx * acx + acy * acy + acz * acz;
  const auto thin = nn < V(1.0f / 256.0f) * ee_ab * ee_ac;
  if (simd::movemask<W>(thin) == 0) return d2;
  const V n_hi = xsimd::sqrt(nn) + V(8.0f * FLT_EPSILON) * xsimd::sqrt(ee_ab * ee_ac);
  const V r_hi = n_hi / (V(2.0f) * xsimd::sqrt(simd::max<W>(ee_ab, ee_ac)));
  const V below = simd::max<W>(xsimd::sqrt(e) - r_hi, zero);
  return simd::select<W>(thin, simd::min<W>(d2, below * below), d2);
}
}  // namespace lanes

/// Lane i: squared distance from p to triangle i of the block (padding lanes: their copied lane-0 triangle).
/// Always inlined: GCC kept it out of line in the closest-point leaf test, which then paid a call and reloaded the
/// block (armadillo, 8192 uniform points, callgrind: -3% instructions per query inlined).
template <int W>
[[gnu::always_inline]] inline simd::vfloat<W> point_triangle_distance2(const TriangleBlock<W>& b, Vec3 p) {
  using V = simd::vfloat<W>;
  using simd::abs;
  using simd::load;
  using simd::max;
  const V px(p.x), py(p.y), pz(p.z), one(1.0f);
  const V ax = load<W>(b.v0_x), ay = load<W>(b.v0_y), az = load<W>(b.v0_z);
  const V abx = load<W>(b.v1_x) - ax, aby = load<W>(b.v1_y) - ay, abz = load<W>(b.v1_z) - az;
  const V acx = load<W>(b.v2_x) - ax, acy = load<W>(b.v2_y) - ay, acz = load<W>(b.v2_z) - az;
  const V apx = px - ax, apy = py - ay, apz = pz - az;
  // Lanes whose differences are not all within [2^-16, 2^16] of unit size (the degree-6 plane terms would leave
  // float's range) are scaled by s = 2^-e, their largest difference then in [1, 4). Exact (a power of two), so
  // lanes in range give bitwise the same result scaled or not, and the rare scaled path only costs when taken.
  const V big = max<W>(max<W>(max<W>(max<W>(abs<W>(abx), abs<W>(aby)), max<W>(abs<W>(abz), abs<W>(acx))),
                              max<W>(max<W>(abs<W>(acy), abs<W>(acz)), max<W>(abs<W>(apx), abs<W>(apy)))),
                       abs<W>(apz));
  if (simd::movemask<W>((big > V(65536.0f)) | (big < V(1.0f / 65536.0f))) == 0)
    return lanes::triangle_distance2_at_scale<W, false>(b, px, py, pz, abx, aby, abz, acx, acy, acz, apx, apy, apz,
                                                        one);
  const V s = lanes::inverse_power_of_two<W>(big);
  const V inv = one / s;
  const V d2 = lanes::triangle_distance2_at_scale<W, true>(b, px, py, pz, abx, aby, abz, acx, acy, acz, apx, apy, apz, s);
  // Back to the input scale: d2 / s^2, in two exact steps (1/s^2 alone may not be representable).
  return d2 * inv * inv;
}

}  // namespace mq::detail
