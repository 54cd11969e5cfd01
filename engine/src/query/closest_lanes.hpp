#pragma once
// The closest-point leaf filter's distance from one point to the W triangles of a block: a lower bound, up to the
// traversal's slack, of each lane's distance (callers decide candidates with the scalar double reference).
//
// Fast form: the region method (Ericson, Real-Time Collision Detection 5.1.5) with every region computed at once and
// picked by selects, from six dot products (three of them shared through the edges' Gram matrix), one division and
// the closest point's offset: about 110 vector operations per block, against ~230 for the edge-and-plane kernel of
// simd/point_triangle_distance.hpp (callgrind, bvh8 batch over the bench's 8192 points: see closest_point.cpp).
// The region method is accurate only for well-shaped triangles: its region tests and barycentrics are ratios of
// degree-4 terms over |ab x ac|^2, so the overestimate grows like eps |ap| / sin^2 of the smallest angle. So:
//   - lanes whose smallest angle has sin^2 below 1/64 ("thin": |ab x ac|^2 < emax^2 / 64, emax the longest squared
//     edge; computed by Lagrange's identity, whose cancellation error is far below that threshold) give 0, so that
//     only the caller's triangle-box bound filters them (degenerate triangles: zero area, zero-length edges, all land
//     here, so no division by zero ever happens on the lanes that are used);
//   - blocks with a lane outside the range where the degree-4 terms stay normal floats (a squared edge or |ap|^2
//     outside [2^-32, 2^32]) use the scaled edge-and-plane kernel instead.
// Measured overestimate over the stress sets of tests/test_closest_lanes.cpp: see there (slack: 1024 ulp).
#include "bvh/triangle_block.hpp"
#include "meshquery/types.hpp"
#include "simd/point_triangle_distance.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {

/// Lane i: a lower bound (up to the slack, see above) of the squared distance from p to triangle i of the block;
/// 0 for thin or degenerate lanes. Never NaN for finite input. `thin` gets the bit set of the lanes given 0 (every
/// lane when the block took the edge-and-plane kernel, whose lanes are all bounds: callers may treat them alike).
template <int W>
[[gnu::always_inline]] inline simd::vfloat<W> closest_lane_distance2(const TriangleBlock<W>& b, Vec3 p,
                                                                     std::uint32_t& thin) {
  using V = simd::vfloat<W>;
  using simd::load;
  using simd::select;
  const V zero(0.0f), one(1.0f);
  const V ax = load<W>(b.v0_x), ay = load<W>(b.v0_y), az = load<W>(b.v0_z);
  const V abx = load<W>(b.v1_x) - ax, aby = load<W>(b.v1_y) - ay, abz = load<W>(b.v1_z) - az;
  const V acx = load<W>(b.v2_x) - ax, acy = load<W>(b.v2_y) - ay, acz = load<W>(b.v2_z) - az;
  const V apx = V(p.x) - ax, apy = V(p.y) - ay, apz = V(p.z) - az;
  // Gram matrix of the edges, and |ap|^2 for the range test.
  const V e11 = abx * abx + aby * aby + abz * abz;
  const V e22 = acx * acx + acy * acy + acz * acz;
  const V e12 = abx * acx + aby * acy + abz * acz;
  const V app = apx * apx + apy * apy + apz * apz;
  const V big = simd::max<W>(simd::max<W>(e11, e22), app);
  const V small = simd::max<W>(e11, e22);
  if (simd::movemask<W>((big > V(0x1p32f)) | (small < V(0x1p-32f))) != 0) {
    thin = (1u << W) - 1u;
    return point_triangle_distance2<W>(b, p);
  }
  const V e33 = e11 + e22 - (e12 + e12);  // |bc|^2
  const V nn = e11 * e22 - e12 * e12;     // |ab x ac|^2
  const V emax = simd::max<W>(small, e33);
  const auto fine = nn * V(64.0f) >= emax * emax;
  thin = ~simd::movemask<W>(fine) & ((1u << W) - 1u);
  // Ericson's d1..d6: ab.ap, ac.ap, ab.bp, ac.bp, ab.cp, ac.cp (bp = ap - ab, cp = ap - ac).
  const V d1 = abx * apx + aby * apy + abz * apz;
  const V d2 = acx * apx + acy * apy + acz * apz;
  const V d3 = d1 - e11, d4 = d2 - e12, d5 = d1 - e12, d6 = d2 - e22;
  const V vc = d1 * d4 - d3 * d2, vb = d5 * d2 - d1 * d6, va = d3 * d6 - d5 * d4;
  // Barycentrics (v, w) = (nv, nw) / den of the region p projects into, picked last to first so the first test in
  // Ericson's order wins: interior, edge bc, edge ac, corner c, edge ab, corner b, corner a.
  V nv = vb, nw = vc, den = nn;
  const V bc_w = d4 - d3, bc_v = d5 - d6;
  const auto on_bc = (va <= zero) & (bc_w >= zero) & (bc_v >= zero);
  nv = select<W>(on_bc, bc_v, nv), nw = select<W>(on_bc, bc_w, nw), den = select<W>(on_bc, e33, den);
  const auto on_ac = (vb <= zero) & (d2 >= zero) & (d6 <= zero);
  nv = select<W>(on_ac, zero, nv), nw = select<W>(on_ac, d2, nw), den = select<W>(on_ac, e22, den);
  const auto at_c = (d6 >= zero) & (d5 <= d6);
  nv = select<W>(at_c, zero, nv), nw = select<W>(at_c, one, nw), den = select<W>(at_c, one, den);
  const auto on_ab = (vc <= zero) & (d1 >= zero) & (d3 <= zero);
  nv = select<W>(on_ab, d1, nv), nw = select<W>(on_ab, zero, nw), den = select<W>(on_ab, e11, den);
  const auto at_b = (d3 >= zero) & (d4 <= d3);
  nv = select<W>(at_b, one, nv), nw = select<W>(at_b, zero, nw), den = select<W>(at_b, one, den);
  const auto at_a = (d1 <= zero) & (d2 <= zero);
  nv = select<W>(at_a, zero, nv), nw = select<W>(at_a, zero, nw);
  // Fine lanes have den > 0 in every region (nn, e11, e22, e33 are all positive there); the others are masked.
  const V inv = one / select<W>(fine & !at_a, den, one);
  const V v = nv * inv, w = nw * inv;
  const V rx = apx - v * abx - w * acx, ry = apy - v * aby - w * acy, rz = apz - v * abz - w * acz;
  return select<W>(fine, rx * rx + ry * ry + rz * rz, zero);
}

template <int W>
[[gnu::always_inline]] inline simd::vfloat<W> closest_lane_distance2(const TriangleBlock<W>& b, Vec3 p) {
  std::uint32_t thin;
  return closest_lane_distance2<W>(b, p, thin);
}

}  // namespace mq::detail
