#pragma once
// Frustum culling for ray packets: one W-wide test per node decides which children no ray of the packet can
// enter, so the per-ray box tests (P rays per child) run only on the others (Embree's coherent packet traversal,
// kernels/bvh/bvh_intersector_hybrid.cpp with common/frustum.h, does the same). Needs every ray of the packet to
// point into one octant, so the near and far planes of each axis are the same for all of them.
//
// Conservative, never culling a child that some ray's own (widened) box test would accept. For axis a, ray i's
// near-plane distance is tn_i = fl(p * r_i - c_i) (one rounding; r = 1/d, c = org/d plus the near pad). Over the
// packet, p * r_i - c_i >= min(p * r_min, p * r_max) - c_max exactly, because it is linear in r_i. That bound is
// evaluated in float with rounding errors below 2^-22 of mag = max(|p r_min|, |p r_max|) + max|c|, and lowered by
// 2^-20 mag; the far-plane bound mirrors it. The ray's test then widens its entry and exit distances by 2^-20 of
// their size; the packet bounds are widened by 2^-19 of theirs, which covers that (the widening is monotone). A NaN
// anywhere (overflowing products) keeps the child.
#include <cstdint>

#include "bvh/wide_node.hpp"
#include "simd/reduce_many.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail::packet_detail {

/// Per-axis bounds of a packet's rays.
template <int W>
struct PacketFrustum {
  /// Per axis a, from 6a: the min and max of 1/d, the max and max |.| of the near-plane constants, the min and max
  /// |.| of the far-plane constants; then the smallest tmin. One array: make_packet_frustum reduces them at once.
  alignas(64) float bounds[19];
  int near_off[3], far_off[3];     ///< float offsets of the near / far plane arrays in a WideNode<W>
  bool usable = false;             ///< false: the rays do not share an octant (no culling)
  float r_min(int a) const { return bounds[6 * a]; }
  float r_max(int a) const { return bounds[6 * a + 1]; }
  float cn_max(int a) const { return bounds[6 * a + 2]; }
  float cn_abs(int a) const { return bounds[6 * a + 3]; }
  float cf_min(int a) const { return bounds[6 * a + 4]; }
  float cf_abs(int a) const { return bounds[6 * a + 5]; }
  float tmin() const { return bounds[18]; }
};

// GCC 12 bug 105593 (see simd/vfloat.hpp): its 16-lane reductions, inlined here, trip -W(maybe-)uninitialized.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
/// Builds the frustum of the rays in `rays` (bit i = ray i, not empty) of a packet `pk` (PacketRays<P>: SoA
/// vectors rdir, c_lo, c_hi, tmin of L lanes, C of them): masked lane-wise accumulation, then all 19 horizontal
/// reductions at once (a minimum as the maximum of the negated values, which is exact).
template <int W, class Packet>
void make_packet_frustum(const Packet& pk, std::uint32_t rays, PacketFrustum<W>& f) {
  using namespace simd;
  constexpr int L = Packet::L, C = Packet::C;
  using vl = vfloat<L>;
  f.usable = false;
  const vl ninf(-inf);
  // Per axis a, acc[6a + ...]: 0 -r_min, 1 r_max, 2 cn_max, 3 cn_abs, 4 -cf_min, 5 cf_abs; acc[18]: -tmin.
  vl acc[19];
  for (int a = 0; a < 3; ++a) {
    std::uint32_t negative = 0;
    for (int c = 0; c < C; ++c) {
      const std::uint32_t bits = (rays >> (c * L)) & (L == 32 ? ~0u : (1u << L) - 1u);
      const vmask<L> in = mask_from_bits<L>(bits);
      const vl r = pk.rdir[a][c];
      const std::uint32_t neg_bits = sign_bits<L>(r) & bits;
      negative |= neg_bits << (c * L);
      const vmask<L> neg = mask_from_bits<L>(neg_bits);
      const vl cn = select<L>(neg, pk.c_hi[a][c], pk.c_lo[a][c]), cf = select<L>(neg, pk.c_lo[a][c], pk.c_hi[a][c]);
      const vl x[6] = {-r, r, cn, abs<L>(cn), -cf, abs<L>(cf)};
      for (int k = 0; k < 6; ++k) {
        const vl y = select<L>(in, x[k], ninf);
        acc[6 * a + k] = c == 0 ? y : max<L>(acc[6 * a + k], y);
      }
      if (a == 0) {
        const vl y = select<L>(in, -pk.tmin[c], ninf);
        acc[18] = c == 0 ? y : max<L>(acc[18], y);
      }
    }
    if (negative != 0 && negative != rays) return;  // mixed octants
    const bool neg = negative != 0;
    f.near_off[a] = (neg ? 3 + a : a) * W;
    f.far_off[a] = (neg ? a : 3 + a) * W;
  }
  // Maxima of acc into f.bounds, then the minima un-negated.
  int k = 0;
  for (; k + L <= 19; k += L) reduce_max_many<L>(acc + k, f.bounds + k);
  for (; k < 19; ++k) f.bounds[k] = reduce_max<L>(acc[k]);
  for (int a = 0; a < 3; ++a) f.bounds[6 * a] = -f.bounds[6 * a], f.bounds[6 * a + 4] = -f.bounds[6 * a + 4];
  f.bounds[18] = -f.bounds[18];
  f.usable = true;
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

/// The children of `node` that some ray of the frustum may enter within [tmin, tfar_max] (tfar_max: the largest
/// current upper bound of the rays). Empty children may be included (their references say so). `entry` receives,
/// per child, a lower bound of every ray's own widened entry distance (intersect_child's tnear): the coherent
/// traversal orders and culls children by it. It may be NaN (then the child is kept and ordered arbitrarily).
template <int W>
inline std::uint32_t frustum_children(const WideNode<W>& node, const PacketFrustum<W>& f, float tfar_max,
                                      simd::vfloat<W>& entry);

/// frustum_children for W boxes laid out as a WideNode's bounds: W floats each of lo x, y, z, then hi x, y, z,
/// from `base` (32-byte aligned).
template <int W>
inline std::uint32_t frustum_boxes(const float* base, const PacketFrustum<W>& f, float tfar_max,
                                   simd::vfloat<W>& entry) {
  using namespace simd;
  using vf = vfloat<W>;
  const vf slack(1.0f / (1 << 20)), widen(1.0f / (1 << 19));
  vf lo(f.tmin()), hi(tfar_max);
  for (int a = 0; a < 3; ++a) {
    const vf pn = load<W>(base + f.near_off[a]), pf = load<W>(base + f.far_off[a]);
    const vf r_min(f.r_min(a)), r_max(f.r_max(a));
    const vf n1 = pn * r_min, n2 = pn * r_max;
    const vf near = min<W>(n1, n2) - vf(f.cn_max(a));
    const vf near_mag = max<W>(abs<W>(n1), abs<W>(n2)) + vf(f.cn_abs(a));
    const vf f1 = pf * r_min, f2 = pf * r_max;
    const vf far = max<W>(f1, f2) - vf(f.cf_min(a));
    const vf far_mag = max<W>(abs<W>(f1), abs<W>(f2)) + vf(f.cf_abs(a));
    lo = max<W>(lo, fmadd<W>(-near_mag, slack, near));
    hi = min<W>(hi, fmadd<W>(far_mag, slack, far));
  }
  lo = fmadd<W>(-abs<W>(lo), widen, lo);
  hi = fmadd<W>(abs<W>(hi), widen, hi);
  entry = lo;
  return ~movemask<W>(lo > hi) & ((1u << W) - 1u);  // NaN compares false: kept
}

template <int W>
inline std::uint32_t frustum_children(const WideNode<W>& node, const PacketFrustum<W>& f, float tfar_max,
                                      simd::vfloat<W>& entry) {
  return frustum_boxes<W>(node.lo_x, f, tfar_max, entry);
}

/// frustum_children without the entry bounds.
template <int W>
inline std::uint32_t frustum_children(const WideNode<W>& node, const PacketFrustum<W>& f, float tfar_max) {
  simd::vfloat<W> entry;
  return frustum_children<W>(node, f, tfar_max, entry);
}

}  // namespace mq::detail::packet_detail
