#pragma once
// A ray packet in structure-of-arrays form and its per-child box test, shared by the general packet traversal
// (ray_packet.hpp) and the coherent one (packet_coherent.hpp).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>

#include "bvh/wide_node.hpp"
#include "meshquery/types.hpp"
#include "query/packet_leaf.hpp"
#include "query/ray_node_test.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {

namespace packet_detail {

/// The rays of one packet, SoA: L rays per vector, C vectors. Lanes not in the packet hold whatever their inputs
/// gave (possibly NaN); they are excluded by the masks everywhere.
template <int P>
struct PacketRays {
  static constexpr int L = std::min(P, simd::max_lanes);
  static constexpr int C = P / L;
  using vf = simd::vfloat<L>;
  vf org[3][C], dir[3][C];  ///< the inputs, for the packet-wide watertight setup (packet_leaf.hpp)
  vf rdir[3][C], c_lo[3][C], c_hi[3][C];
  vf tmin[C];
  vf tfar[C];  ///< the ray's tmax, shrunk to its closest hit so far; -1 once an any-hit ray is done
};

/// Fills `pk` for rays[0, n <= P), SIMD over the rays. Returns in `valid` the rays that can hit at all (exactly
/// NodeRay::valid) and in `packet` those of them the fast box form can represent (!NodeRay::robust).
template <int P>
void setup(std::span<const Ray> rays, PacketRays<P>& pk, std::uint32_t& valid, std::uint32_t& packet) {
  using namespace simd;
  constexpr int L = PacketRays<P>::L;
  using vf = vfloat<L>;
  // The fields ox oy oz dx dy dz tmin tmax of the rays, SoA: C vectors of L lanes each, kept in registers (a
  // vector load of values just stored in pieces would stall on store forwarding).
  vf in[8][PacketRays<P>::C];
  const int n = static_cast<int>(rays.size());
  static_assert(sizeof(Ray) == 8 * sizeof(float) && offsetof(Ray, tmax) == 7 * sizeof(float));
  static_assert(L == 8 || L == 16);
  if (n == P) {  // full packet: 8 x 8 transposes of the 32-byte records
    for (int c = 0; c < PacketRays<P>::C; ++c) {
      vfloat<8> t[L / 8][8];
      for (int h = 0; h < L / 8; ++h) transpose_8x8(&rays[c * L + h * 8].origin.x, t[h]);
      for (int k = 0; k < 8; ++k) {
        if constexpr (L == 8) {
          in[k][c] = t[0][k];
        } else {
          in[k][c] = concat(t[0][k], t[1][k]);
        }
      }
    }
  } else {
    alignas(64) float buf[8][P];
    for (int i = 0; i < P; ++i) {
      const Ray& r = rays[i < n ? i : 0];
      buf[0][i] = r.origin.x, buf[1][i] = r.origin.y, buf[2][i] = r.origin.z;
      buf[3][i] = r.direction.x, buf[4][i] = r.direction.y, buf[5][i] = r.direction.z;
      buf[6][i] = r.tmin, buf[7][i] = r.tmax;
    }
    for (int k = 0; k < 8; ++k)
      for (int c = 0; c < PacketRays<P>::C; ++c) in[k][c] = load<L>(buf[k] + c * L);
  }
  valid = packet = 0;
  const vf big(inf), zero(0.0f), eps(node_widen), limit(1e37f);
  for (int c = 0; c < PacketRays<P>::C; ++c) {
    vmask<L> ok = in[6][c] <= in[7][c];  // tmin <= tmax, neither NaN
    // The fast form also needs tmin >= 0 (NodeRay::robust): its single-ray box test widens by one multiply.
    vmask<L> nonzero = vf(0.0f) != vf(0.0f), some_rdir = nonzero, fast = ok & (in[6][c] >= zero);
    for (int k = 0; k < 3; ++k) {
      const vf o = in[k][c], d = in[3 + k][c];
      pk.org[k][c] = o;
      pk.dir[k][c] = d;
      ok = ok & (abs<L>(o) < big) & (abs<L>(d) < big);
      nonzero = nonzero | (d != zero);
      const vf rdir = vf(1.0f) / d;
      const vf cc = o * rdir;
      const vf pad = abs<L>(cc) * eps;
      const vmask<L> neg = as_fmask<L>(as_int<L>(d) < vint<L>(0));
      // lo is the near plane of a non-negative direction: pad it towards smaller t, hi towards larger t.
      pk.rdir[k][c] = rdir;
      pk.c_lo[k][c] = select<L>(neg, cc - pad, cc + pad);
      pk.c_hi[k][c] = select<L>(neg, cc + pad, cc - pad);
      const vmask<L> finite_rdir = abs<L>(rdir) < big;
      some_rdir = some_rdir | finite_rdir;
      // A packet ray may finish on the single-ray fast form, which also needs a normal 1/d (NodeRay::robust).
      fast = fast & finite_rdir & (abs<L>(rdir) >= vf(0x1p-126f)) & (abs<L>(cc) + (pad + pad) < limit);
    }
    const std::uint32_t in_range = c * L >= n ? 0u : (n - c * L >= 32 ? ~0u : (1u << (n - c * L)) - 1u);
    const std::uint32_t v = movemask<L>(ok & nonzero & some_rdir) & in_range;
    valid |= v << (c * L);
    packet |= (v & movemask<L>(fast)) << (c * L);
    pk.tmin[c] = in[6][c];
    pk.tfar[c] = in[7][c];
  }
}

// GCC 12 bug 105593 (see simd/vfloat.hpp): the 16-lane intrinsics inlined into the packet box test trip
// -W(maybe-)uninitialized.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
/// Box test of the box [lo, hi] for all rays of the packet; returns the bit set of rays hitting it (before masking
/// by the active set) and their widened entry distances in `tnear`. Monotone in the box: a ray that hits a box also
/// hits every box containing it (each bound enters one rounded fmsub, then min / max and a positive scaling).
template <int P>
inline std::uint32_t intersect_box(const float (&lo_s)[3], const float (&hi_s)[3], const PacketRays<P>& pk,
                                   float* tnear) {
  using namespace simd;
  constexpr int L = PacketRays<P>::L;
  using vf = vfloat<L>;
  const vf lo[3] = {vf(lo_s[0]), vf(lo_s[1]), vf(lo_s[2])};
  const vf hi[3] = {vf(hi_s[0]), vf(hi_s[1]), vf(hi_s[2])};
  const vf lo_scale(1.0f - node_widen), hi_scale(1.0f + node_widen);
  std::uint32_t mask = 0;
  for (int c = 0; c < PacketRays<P>::C; ++c) {
    vf t0 = pk.tmin[c], t1 = pk.tfar[c];
    for (int a = 0; a < 3; ++a) {
      const vf ta = fmsub<L>(lo[a], pk.rdir[a][c], pk.c_lo[a][c]);
      const vf tb = fmsub<L>(hi[a], pk.rdir[a][c], pk.c_hi[a][c]);
      t0 = max<L>(t0, min<L>(ta, tb));
      t1 = min<L>(t1, max<L>(ta, tb));
    }
    // Widened as the single-ray fast form does (ray_node_test.hpp), one multiply each: a packet ray has
    // tmin >= 0 (setup), so t0 >= 0 and t0 - |t0| * eps = t0 * (1 - eps) bitwise; t1 + |t1| * eps = t1 * (1 + eps)
    // for t1 >= 0, and a negative t1 stays below t0 either way. Lanes outside the packet are masked by the caller.
    t0 = t0 * lo_scale;
    t1 = t1 * hi_scale;
    store<L>(tnear + c * L, t0);
    mask |= movemask<L>(t0 <= t1) << (c * L);
  }
  return mask;
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

/// The single-ray fast form's box constants (ray_node_test.hpp: make_node_ray's rdir_near, rdir_far, c_near,
/// c_far) of a packet whose rays all point into one octant, SoA. With the near and far planes of each axis the
/// same for every ray, each slab is one FMA against the plane the octant picks, with no min / max of the two
/// planes and no widening multiply: lane by lane the single-ray kernel's own node test (same constants, same
/// operations), so it is conservative for the same reasons.
template <int P>
struct PacketOctantRays {
  static constexpr int L = PacketRays<P>::L;
  static constexpr int C = PacketRays<P>::C;
  using vf = simd::vfloat<L>;
  vf rdir_near[3][C], rdir_far[3][C], c_near[3][C], c_far[3][C];
  int near_off[3], far_off[3];  ///< float offsets of the near / far plane arrays inside a WideNode
};

/// Fills `o` from the packet `pk` whose rays (those of interest) share the octant given by the plane offsets
/// (PacketFrustum::near_off / far_off of width W).
template <int W, int P>
inline void make_packet_octant_rays(const PacketRays<P>& pk, const int (&near_off)[3], const int (&far_off)[3],
                                    PacketOctantRays<P>& o) {
  using vf = typename PacketOctantRays<P>::vf;
  const vf lo_scale(1.0f - node_widen), hi_scale(1.0f + node_widen);
  for (int a = 0; a < 3; ++a) {
    const bool neg = near_off[a] != a * W;  // a negative direction enters through hi
    o.near_off[a] = near_off[a];
    o.far_off[a] = far_off[a];
    for (int c = 0; c < PacketRays<P>::C; ++c) {
      // setup's c_lo / c_hi pair org * rdir -+ pad with the lo / hi plane; near takes + pad, far - pad.
      const vf cn = neg ? pk.c_hi[a][c] : pk.c_lo[a][c], cf = neg ? pk.c_lo[a][c] : pk.c_hi[a][c];
      o.c_near[a][c] = cn * lo_scale;
      o.c_far[a][c] = cf * hi_scale;
      o.rdir_near[a][c] = pk.rdir[a][c] * lo_scale;
      o.rdir_far[a][c] = pk.rdir[a][c] * hi_scale;
    }
  }
}

/// Box test of child `k` of `node` for all rays of a one-octant packet `pk` with constants `o`: the rays whose
/// single-ray fast-form node test (intersect_node<W, false>) hits the child within [tmin, tfar], before masking by
/// the active set. Empty children never hit.
template <int W, int P>
inline std::uint32_t intersect_child_octant(const WideNode<W>& node, int k, const PacketRays<P>& pk,
                                            const PacketOctantRays<P>& o) {
  using namespace simd;
  constexpr int L = PacketRays<P>::L;
  using vf = vfloat<L>;
  const float* base = node.lo_x + k;
  const vf pn[3] = {vf(base[o.near_off[0]]), vf(base[o.near_off[1]]), vf(base[o.near_off[2]])};
  const vf pf[3] = {vf(base[o.far_off[0]]), vf(base[o.far_off[1]]), vf(base[o.far_off[2]])};
  std::uint32_t mask = 0;
  for (int c = 0; c < PacketRays<P>::C; ++c) {
    vf tn[3], tf[3];
    for (int a = 0; a < 3; ++a) {
      tn[a] = fmsub<L>(pn[a], o.rdir_near[a][c], o.c_near[a][c]);
      tf[a] = fmsub<L>(pf[a], o.rdir_far[a][c], o.c_far[a][c]);
    }
    const vf t0 = max<L>(max<L>(tn[0], tn[1]), max<L>(tn[2], pk.tmin[c]));
    const vf t1 = min<L>(min<L>(tf[0], tf[1]), min<L>(tf[2], pk.tfar[c]));
    mask |= movemask<L>(t0 <= t1) << (c * L);
  }
  return mask;
}

/// Box test of child `k` of `node` for all rays of the packet (intersect_box).
template <int W, int P>
inline std::uint32_t intersect_child(const WideNode<W>& node, int k, const PacketRays<P>& pk, float* tnear) {
  const float lo[3] = {node.lo_x[k], node.lo_y[k], node.lo_z[k]};
  const float hi[3] = {node.hi_x[k], node.hi_y[k], node.hi_z[k]};
  return intersect_box<P>(lo, hi, pk, tnear);
}

/// The union of a node's child boxes (empty lanes, lo = +inf and hi = -inf, leave it unchanged), for the packet
/// pre-test of rays_reaching_root; `ordered` is false when some bound is NaN (a tree loaded without validation).
struct RootBox {
  float lo[3], hi[3];
  bool ordered;
};

/// A RootBox made on first use, so that packets of rays that cannot hit never read the tree; one per sequence of
/// packets traced by one thread.
struct LazyRootBox {
  RootBox box;
  bool ready = false;
};

template <int W>
inline RootBox root_box(const WideNode<W>& root) {
  using namespace simd;
  const vfloat<W> b[6] = {load<W>(root.lo_x), load<W>(root.lo_y), load<W>(root.lo_z),
                          load<W>(root.hi_x), load<W>(root.hi_y), load<W>(root.hi_z)};
  vmask<W> ordered = b[0] == b[0];
  for (int k = 1; k < 6; ++k) ordered = ordered & (b[k] == b[k]);
  RootBox r;
  r.ordered = movemask<W>(ordered) == (1u << W) - 1u;
  for (int a = 0; a < 3; ++a) r.lo[a] = reduce_min<W>(b[a]), r.hi[a] = reduce_max<W>(b[3 + a]);
  return r;
}

/// The rays of the packet that may hit something in the subtree of the root whose root_box is `box`: those
/// hitting the union. A ray that misses the union misses every child box (intersect_box is monotone in the box),
/// so it misses the whole tree. All rays when a bound is NaN, where the union could differ from the children's own
/// tests.
template <int P>
inline std::uint32_t rays_reaching_root(const RootBox& box, const PacketRays<P>& pk) {
  if (!box.ordered) return ~0u;
  alignas(64) float tnear[P];
  return intersect_box<P>(box.lo, box.hi, pk, tnear);
}

/// rays_reaching_root for the root node itself.
template <int W, int P>
inline std::uint32_t rays_reaching_root(const WideNode<W>& root, const PacketRays<P>& pk) {
  return rays_reaching_root<P>(root_box<W>(root), pk);
}

}  // namespace packet_detail
}  // namespace mq::detail
