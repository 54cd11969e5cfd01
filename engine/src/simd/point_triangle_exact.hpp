#pragma once
// The closest-point reference's squared distance (math/closest_triangle.cpp, closest_point_on_triangle_d) for all
// lanes of a leaf block at once, in double SIMD: bitwise the same value as the scalar reference on every real lane.
// It performs the same IEEE operations in the same order (the project compiles with -ffp-contract=off, so neither
// side fuses; float -> double conversions are exact), with the reference's branches turned into selects: every
// region's candidate is computed and the one the scalar code would return is picked. So a closest-point query can
// decide a block's candidate lanes in one call instead of one scalar call (and its mispredicted region branches) per
// lane, and still return exactly the naive scene's answer.
#include <cstdint>

#include "bvh/triangle_block.hpp"
#include "math/dvec3.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {

namespace exact_lanes {

/// D double lanes: 4 (AVX2) always, 8 with AVX-512F.
template <int D>
struct DoubleArch;
template <>
struct DoubleArch<4> {
  using type = xsimd::avx2;
};
#if defined(__AVX512F__)
template <>
struct DoubleArch<8> {
  using type = xsimd::avx512f;
};
inline constexpr int max_double_lanes = 8;
#else
inline constexpr int max_double_lanes = 4;
#endif

template <int D>
using vdouble = xsimd::batch<double, typename DoubleArch<D>::type>;

/// D consecutive floats (any alignment), widened to doubles (exact).
template <int D>
inline vdouble<D> load_widen(const float* p) {
  if constexpr (D == 4) {
    return vdouble<4>(_mm256_cvtps_pd(_mm_loadu_ps(p)));
  } else {
#if defined(__AVX512F__)
    // (the zero-masked form: GCC 12's plain _mm512_cvtps_pd trips -Wmaybe-uninitialized, GCC bug 105593)
    return vdouble<8>(_mm512_maskz_cvtps_pd(0xFF, _mm256_loadu_ps(p)));
#endif
  }
}

template <int D>
struct V3 {
  vdouble<D> x, y, z;
};
template <int D>
inline V3<D> operator-(const V3<D>& a, const V3<D>& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
template <int D>
inline V3<D> operator+(const V3<D>& a, const V3<D>& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
template <int D>
inline V3<D> operator*(const V3<D>& a, const vdouble<D>& s) {
  return {a.x * s, a.y * s, a.z * s};
}
// dot and cross as math/dvec3.hpp writes them (same operation order).
template <int D>
inline vdouble<D> dot(const V3<D>& a, const V3<D>& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <int D>
inline V3<D> cross(const V3<D>& a, const V3<D>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

/// Squared distance from p to the closest point of segment [a, a + e] that segment_parameter and lerp give
/// (math/dvec3.hpp), d = p - a.
template <int D>
inline vdouble<D> segment_dist2(const V3<D>& p, const V3<D>& a, const V3<D>& b, const V3<D>& e, const V3<D>& d) {
  const vdouble<D> zero(0.0), one(1.0);
  const vdouble<D> len2 = dot(e, e);
  const vdouble<D> raw = dot(d, e) / len2;
  vdouble<D> t = xsimd::select(raw < zero, zero, xsimd::select(raw > one, one, raw));
  t = xsimd::select(len2 > zero, t, zero);
  const V3<D> at = a + e * t;
  const auto end = t == one;  // lerp returns b itself at t = 1
  const V3<D> q{xsimd::select(end, b.x, at.x), xsimd::select(end, b.y, at.y), xsimd::select(end, b.z, at.z)};
  const V3<D> r = p - q;
  return dot(r, r);
}

/// Bit i set <=> lane i of m is true.
template <int D>
inline std::uint32_t bits_of(const xsimd::batch_bool<double, typename DoubleArch<D>::type>& m) {
  if constexpr (D == 4) {
    return static_cast<std::uint32_t>(_mm256_movemask_pd(m));
  } else {
#if defined(__AVX512F__)
    return static_cast<std::uint32_t>(static_cast<__mmask8>(m));
#endif
  }
}

/// closest_point_on_triangle_d(p, a, b, c).dist2 for the lanes of `need` (a bit set; the other lanes: unspecified),
/// finite inputs. The regions are tried in the reference's order, and the later (dearer: the interior's two divisions,
/// the edges' three) only when some needed lane is not settled yet: the ties around a closest corner, the most
/// common candidates, are all settled by the corner tests.
template <int D>
inline vdouble<D> triangle_dist2(const V3<D>& p, const V3<D>& a, const V3<D>& b, const V3<D>& c, std::uint32_t need) {
  const vdouble<D> zero(0.0), one(1.0);
  const V3<D> ab = b - a, ac = c - a, ap = p - a;
  // (0) Vertex regions, in the reference's order a, b, c.
  const auto at_a = (dot(ap, ab) <= zero) & (dot(ap, ac) <= zero);
  const V3<D> bc = c - b, bp = p - b;
  const auto at_b = (dot(bp, ab) >= zero) & (dot(bp, bc) <= zero);
  const V3<D> cp = p - c;
  const auto at_c = (dot(cp, ac) >= zero) & (dot(cp, bc) >= zero);
  vdouble<D> d = xsimd::select(at_c, dot(cp, cp), vdouble<D>(0.0));
  d = xsimd::select(at_b, dot(bp, bp), d);
  d = xsimd::select(at_a, dot(ap, ap), d);
  const auto corner = at_a | at_b | at_c;
  if ((bits_of<D>(corner) & need) == need) return d;
  // (1) Interior projection, where the plane is well defined.
  const V3<D> n = cross(ab, ac);
  const vdouble<D> nn = dot(n, n);
  const auto plane = nn > vdouble<D>(1e-16) * dot(ab, ab) * dot(ac, ac);
  const vdouble<D> beta = dot(cross(ap, ac), n) / nn;
  const vdouble<D> gamma = dot(cross(ab, ap), n) / nn;
  const auto inside = (!corner) & plane & (beta >= zero) & (gamma >= zero) & (beta + gamma <= one);
  const V3<D> q = a + ab * beta + ac * gamma;
  const V3<D> dq = p - q;
  d = xsimd::select(inside, dot(dq, dq), d);
  const auto settled = corner | inside;
  if ((bits_of<D>(settled) & need) == need) return d;
  // (2) The edges ab, ac, bc; the nearest (the value is the same whichever of equal ones the reference keeps).
  vdouble<D> e = segment_dist2(p, a, b, ab, ap);
  const vdouble<D> e_ac = segment_dist2(p, a, c, ac, ap);
  e = xsimd::select(e_ac < e, e_ac, e);
  const vdouble<D> e_bc = segment_dist2(p, b, c, bc, bp);
  e = xsimd::select(e_bc < e, e_bc, e);
  return xsimd::select(settled, d, e);
}

}  // namespace exact_lanes

/// out[i] = closest_point_on_triangle_d(p, corners of lane i).dist2, bitwise, for every lane i of `lanes` (a bit
/// set of real lanes of the block; lanes outside it: unspecified). Precondition: those lanes' corners are finite.
template <int W>
[[gnu::always_inline]] inline void exact_lane_distance2(const TriangleBlock<W>& blk, const DVec3& p,
                                                        std::uint32_t lanes, double (&out)[W]) {
  constexpr int D = W < exact_lanes::max_double_lanes ? W : exact_lanes::max_double_lanes;
  using VD = exact_lanes::vdouble<D>;
  using exact_lanes::load_widen;
  const exact_lanes::V3<D> pv{VD(p.x), VD(p.y), VD(p.z)};
  for (int k = 0; k < W; k += D) {
    if (((lanes >> k) & ((1u << D) - 1u)) == 0) continue;
    const exact_lanes::V3<D> a{load_widen<D>(blk.v0_x + k), load_widen<D>(blk.v0_y + k), load_widen<D>(blk.v0_z + k)};
    const exact_lanes::V3<D> b{load_widen<D>(blk.v1_x + k), load_widen<D>(blk.v1_y + k), load_widen<D>(blk.v1_z + k)};
    const exact_lanes::V3<D> c{load_widen<D>(blk.v2_x + k), load_widen<D>(blk.v2_y + k), load_widen<D>(blk.v2_z + k)};
    exact_lanes::triangle_dist2<D>(pv, a, b, c, (lanes >> k) & ((1u << D) - 1u)).store_unaligned(out + k);
  }
}

/// The lanes i of `lanes` whose d[i] is below best2 (`below`) and equal to it (`equal`), finite or infinite d[i] and
/// best2 (NaN lanes: in neither). `d` as exact_lane_distance2 leaves it (lanes outside `lanes` are ignored).
template <int W>
[[gnu::always_inline]] inline void lanes_below_or_equal(const double (&d)[W], std::uint32_t lanes, double best2,
                                                        std::uint32_t& below, std::uint32_t& equal) {
  constexpr int D = W < exact_lanes::max_double_lanes ? W : exact_lanes::max_double_lanes;
  using VD = exact_lanes::vdouble<D>;
  below = 0, equal = 0;
  for (int k = 0; k < W; k += D) {
    const VD v = VD::load_unaligned(d + k);
    below |= exact_lanes::bits_of<D>(v < VD(best2)) << k;
    equal |= exact_lanes::bits_of<D>(v == VD(best2)) << k;
  }
  below &= lanes, equal &= lanes;
}

/// The lanes of blk whose prim id is below `prim`, as unsigned integers (padding lanes hold invalid_prim, the largest:
/// never below). With lanes_below_or_equal, the lanes that beat a best (dist2, prim) under the naive scene's rule.
template <int W>
[[gnu::always_inline]] inline std::uint32_t prims_below(const TriangleBlock<W>& blk, std::uint32_t prim) {
  // Unsigned order through signed compares: flip the sign bits.
  const simd::vint<W> flip(std::int32_t(0x80000000u));
  const simd::vint<W> lanes = simd::load_int<W>(blk.prim) ^ flip;
  return simd::movemask<W>(simd::as_fmask<W>(lanes < (simd::vint<W>(std::int32_t(prim)) ^ flip)));
}

}  // namespace mq::detail
