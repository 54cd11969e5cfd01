#pragma once
// The W-wide ray/box test of the single-ray kernels: one ray against all W child boxes of a WideNode<W>.
//
// Per ray, once (NodeRay): the inverse direction, origin x inverse direction, and the octant, so each slab is one
// FMA and the near/far planes are picked by offsets into the node without a branch (Embree's TravRay in
// kernels/bvh/node_intersector1.h; pbrt's dirIsNeg).
//
// Conservative ("slightly widened") like Woop, Benthin, Wald 2013 section 3.3 and Embree's robust mode, so a ray
// whose watertight triangle test hits is never culled by a box of that triangle, also far from the origin:
//  - t = plane * rdir - round(org * rdir) is off by up to half an ulp of org * rdir, an ABSOLUTE error that grows
//    with |org| (1e5 offsets); it is covered by subtracting `pad` = |org * rdir| * 2^-20 from the near offset and
//    adding it to the far one (still one FMA per slab);
//  - the remaining errors (the rounded 1/d, the FMA's rounding, the triangle test's own t) are relative: tnear
//    and tfar are widened by |t| * 2^-20 after the reductions (robust form: two FMAs per node, not per slab).
// The fast form (tmin >= 0, finite normal 1/d, no overflow) folds that widening into its per-ray constants: near
// slabs use rdir * (1 - eps) and c_near * (1 - eps), far slabs rdir * (1 + eps) and c_far * (1 + eps), each
// rounded once, and tmin / tfar_limit enter unwidened. Why this stays conservative: with a = 1 -+ eps the fmsub
// computes a * (p * rdir - c) up to its own rounding (relative, u = 2^-24 of |t|) plus the two roundings of the
// constants, u * |p * rdir| + u * |c| <= u * |t| + 2u * |c| ABSOLUTE (|p * rdir| <= |t| + |c|). The |c| part is
// well inside the pad (2^-20 |c| = 16u |c|, of which the rounded org * rdir needs 0.5u); the |t| part adds one u
// to the relative budget, as the dropped widening multiply's own rounding did before. tmin and tfar_limit need
// no widening: a triangle hit the box test must keep has tmin <= t <= tfar_limit in the triangle test's own t.
// (1/d must be normal for rdir * a to round relatively: |d| > 2^126 takes the robust form.)
// Rays the FMA form cannot represent (a zero or denormal direction component: 1/d = inf; org * rdir overflowing)
// use the robust form t = (plane - org) * rdir with rdir = +-inf, where 0 * inf = NaN (ray in a slab's plane) is
// dropped by NaN-ignoring min/max (Williams et al. 2005, "An Efficient and Robust Ray-Box Intersection
// Algorithm"): exact semantics for axis-parallel rays, at one extra subtract per slab.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "math/watertight.hpp"

#include "bvh/wide_node.hpp"
#include "meshquery/types.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {

/// Scalar per-ray constants of the box test. `robust` selects the subtract-then-multiply form: for rays the
/// fast (FMA) form cannot represent, and for tmin < 0 (the fast form's widening, folded into positive scale
/// factors of its constants, relies on tnear >= 0).
struct NodeRay {
  alignas(16) float org[4];
  alignas(16) float rdir[4];
  alignas(16) float c_near[4], c_far[4];  ///< fast form: (org * rdir +- pad) * (1 -+ node_widen)
  alignas(16) float rdir_near[4], rdir_far[4];  ///< fast form: rdir * (1 -+ node_widen)
  int near_off[3], far_off[3];  ///< float offsets of the near / far plane arrays inside a WideNode<W>, per axis
  float tmin, tmax;
  bool robust;
  /// The ray can hit anything: ray_is_valid and some 1/d finite. This equals make_watertight_ray(r).valid, which
  /// asks 1/d[kz] to be finite for the largest |d[kz]| (1/x is monotonic, so that holds iff some 1/d_k is finite).
  bool valid;
};

/// Relative widening of tnear / tfar (8 ulp of 1.0).
inline constexpr float node_widen = 1.0f / (1 << 20);

/// The plane offsets of each direction octant (bit k of the row = the sign bit of d_k): near_off[0..2] then
/// far_off[0..2], in floats inside a WideNode<W>. A non-negative direction enters through lo and leaves through
/// hi; lo_x = 0, lo_y = W, lo_z = 2W, hi_x = 3W, ... One row load per ray instead of per-axis selects.
template <int W>
inline constexpr std::array<std::array<int, 6>, 8> plane_offsets = [] {
  std::array<std::array<int, 6>, 8> t{};
  for (int o = 0; o < 8; ++o)
    for (int k = 0; k < 3; ++k) {
      const bool nk = (o >> k) & 1;
      t[o][k] = (nk ? 3 + k : k) * W;
      t[o][3 + k] = (nk ? k : 3 + k) * W;
    }
  return t;
}();

/// Precomputes NodeRay for node width W (one 4-lane division for the three 1/d).
template <int W>
inline NodeRay make_node_ray(const Ray& r) {
  using v4 = simd::vfloat<4>;
  static_assert(sizeof(Ray) == 32 && offsetof(Ray, direction) == 12);
  NodeRay n;
  // Lanes 0..2 = x, y, z; lane 3 is whatever follows in the Ray (ignored).
  const v4 o = simd::loadu<4>(&r.origin.x), d = simd::loadu<4>(&r.direction.x);
  const v4 rdir = v4(1.0f) / d;  // +-inf for +-0
  const v4 c = o * rdir;
  const v4 pad = simd::abs<4>(c) * v4(node_widen);
  simd::store<4>(n.org, o);
  simd::store<4>(n.rdir, rdir);
  const v4 lo_scale(1.0f - node_widen), hi_scale(1.0f + node_widen);
  simd::store<4>(n.c_near, (c + pad) * lo_scale);
  simd::store<4>(n.c_far, (c - pad) * hi_scale);
  simd::store<4>(n.rdir_near, rdir * lo_scale);
  simd::store<4>(n.rdir_far, rdir * hi_scale);
  const std::uint32_t finite_rdir = simd::movemask<4>(simd::abs<4>(rdir) < v4(inf)) & 7u;
  // The fast form's folded widening needs a normal 1/d (relative rounding of rdir * (1 -+ eps)); |d| > 2^126
  // gives a denormal 1/d and the robust form.
  const std::uint32_t normal_rdir = simd::movemask<4>(simd::abs<4>(rdir) >= v4(0x1p-126f)) & 7u;
  const std::uint32_t c_ok = simd::movemask<4>(simd::abs<4>(c) + (pad + pad) < v4(1e37f)) & 7u;
  const std::uint32_t neg = simd::sign_bits<4>(d) & 7u;  // sign bits, -0 included
  const std::array<int, 6>& off = plane_offsets<W>[neg];
  for (int k = 0; k < 3; ++k) {
    n.near_off[k] = off[k];
    n.far_off[k] = off[3 + k];
  }
  n.robust = (finite_rdir & normal_rdir & c_ok) != 7u || !(r.tmin >= 0.0f);  // the fast form's widening assumes tmin >= 0
  // ray_is_valid(r) && finite_rdir != 0, without branches: finite origin and direction (NaN compares false),
  // tmin <= tmax, and some finite 1/d_k. The last one also stands for ray_is_valid's max_k |d_k| * FLT_MAX >= 1:
  // for float d both hold exactly when |d| > 2^-128 (tested on the ulps around 1 / FLT_MAX).
  const std::uint32_t finite =
      simd::movemask<4>(simd::abs<4>(o) < v4(inf)) & simd::movemask<4>(simd::abs<4>(d) < v4(inf)) & 7u;
  n.valid = (finite == 7u) & (r.tmin <= r.tmax) & (finite_rdir != 0);
  n.tmin = r.tmin;
  n.tmax = r.tmax;
  return n;
}

/// NodeRay broadcast to W lanes (with its plane offsets and t-range copied, so a traversal loop holding a local
/// NodeRayV keeps them in registers).
template <int W>
struct NodeRayV {
  using vf = simd::vfloat<W>;
  vf org[3], rdir[3], c_near[3], c_far[3];
  vf rdir_far[3];  ///< fast form only (its rdir is rdir * (1 - eps), this one rdir * (1 + eps))
  vf tmin;
  int near_off[3], far_off[3];
  float tmax;

  NodeRayV() = default;  // unset: assign before use (make_fast_node_ray)
  explicit NodeRayV(const NodeRay& n) : tmin(n.tmin), tmax(n.tmax) {
    for (int k = 0; k < 3; ++k) {
      // Each form broadcasts only what it reads; the other form's fields are zero.
      org[k] = n.robust ? vf(n.org[k]) : vf(0.0f);
      c_near[k] = n.robust ? vf(0.0f) : vf(n.c_near[k]);
      c_far[k] = n.robust ? vf(0.0f) : vf(n.c_far[k]);
      rdir[k] = vf(n.robust ? n.rdir[k] : n.rdir_near[k]);
      rdir_far[k] = vf(n.robust ? 0.0f : n.rdir_far[k]);
      near_off[k] = n.near_off[k];
      far_off[k] = n.far_off[k];
    }
  }
  /// For one known form (n.robust == Robust): broadcasts only what that form's box test reads, leaving the other
  /// form's fields unset (intersect_node<W, Robust> never reads them).
  template <bool Robust>
  NodeRayV(const NodeRay& n, std::bool_constant<Robust>) : tmin(n.tmin), tmax(n.tmax) {
    for (int k = 0; k < 3; ++k) {
      if constexpr (Robust) {
        org[k] = vf(n.org[k]);
        rdir[k] = vf(n.rdir[k]);
      } else {
        c_near[k] = vf(n.c_near[k]);
        c_far[k] = vf(n.c_far[k]);
        rdir[k] = vf(n.rdir_near[k]);
        rdir_far[k] = vf(n.rdir_far[k]);
      }
      near_off[k] = n.near_off[k];
      far_off[k] = n.far_off[k];
    }
  }
};

/// The fast-form NodeRayV of `r` straight from the ray (no NodeRay in between), for the batch loops, which answer
/// every other ray with the per-ray kernel. Returns true, with `v` set as NodeRayV(make_node_ray<W>(r),
/// std::false_type{}) would set it, exactly when make_node_ray<W>(r) is valid and not robust; false leaves `v`
/// unspecified. The test is shorter than make_node_ray's: on x, y, z, 0 < |1/d| < inf (d finite, not zero or
/// denormal), |org * rdir| + 2 pad < 1e37 (which fails for an inf or NaN origin, since 1/d is finite and nonzero
/// there), and 0 <= tmin <= tmax.
template <int W>
[[gnu::always_inline]] inline bool make_fast_node_ray(const Ray& r, NodeRayV<W>& v) {
  using v4 = simd::vfloat<4>;
  using vf = simd::vfloat<W>;
  static_assert(sizeof(Ray) == 32 && offsetof(Ray, direction) == 12);
  const v4 o = simd::loadu<4>(&r.origin.x), d = simd::loadu<4>(&r.direction.x);  // lane 3: ignored
  const v4 rdir = v4(1.0f) / d;
  const v4 c = o * rdir;
  const v4 ac = simd::abs<4>(c), ar = simd::abs<4>(rdir);
  const v4 pad = ac * v4(node_widen);
  const std::uint32_t ok =
      simd::movemask<4>((ar < v4(inf)) & (ar >= v4(0x1p-126f)) & (ac + (pad + pad) < v4(1e37f))) & 7u;
  if (ok != 7u || !(r.tmin >= 0.0f && r.tmin <= r.tmax)) return false;
  const v4 lo_scale(1.0f - node_widen), hi_scale(1.0f + node_widen);
  alignas(16) float cn[4], cf[4], rd[4], rf[4];
  simd::store<4>(cn, (c + pad) * lo_scale);
  simd::store<4>(cf, (c - pad) * hi_scale);
  simd::store<4>(rd, rdir * lo_scale);
  simd::store<4>(rf, rdir * hi_scale);
  const std::array<int, 6>& off = plane_offsets<W>[simd::sign_bits<4>(d) & 7u];
  for (int k = 0; k < 3; ++k) {
    v.c_near[k] = vf(cn[k]);
    v.c_far[k] = vf(cf[k]);
    v.rdir[k] = vf(rd[k]);
    v.rdir_far[k] = vf(rf[k]);
    v.near_off[k] = off[k];
    v.far_off[k] = off[3 + k];
  }
  v.tmin = vf(r.tmin);
  v.tmax = r.tmax;
  return true;
}

/// Tests the ray against the W child boxes of `node` within [ray.tmin, tfar_limit] (inclusive). Returns the bit
/// set of children hit; `tnear` receives each child's (widened) entry distance. Empty lanes never hit.
template <int W, bool Robust>
inline std::uint32_t intersect_node(const WideNode<W>& node, const NodeRayV<W>& r, float tfar_limit,
                                    simd::vfloat<W>& tnear) {
  using namespace simd;
  using vf = vfloat<W>;
  const float* base = node.lo_x;
  vf tn[3], tf[3];
  for (int k = 0; k < 3; ++k) {
    const vf pn = load<W>(base + r.near_off[k]), pf = load<W>(base + r.far_off[k]);
    if constexpr (Robust) {
      tn[k] = (pn - r.org[k]) * r.rdir[k];
      tf[k] = (pf - r.org[k]) * r.rdir[k];
    } else {
      tn[k] = fmsub<W>(pn, r.rdir[k], r.c_near[k]);
      tf[k] = fmsub<W>(pf, r.rdir_far[k], r.c_far[k]);
    }
  }
  vf t0, t1;
  if constexpr (Robust) {
    t0 = max_or_acc<W>(tn[0], max_or_acc<W>(tn[1], max_or_acc<W>(tn[2], r.tmin)));
    t1 = min_or_acc<W>(tf[0], min_or_acc<W>(tf[1], min_or_acc<W>(tf[2], vf(tfar_limit))));
  } else {
    t0 = max<W>(max<W>(tn[0], tn[1]), max<W>(tn[2], r.tmin));
    t1 = min<W>(min<W>(tf[0], tf[1]), min<W>(tf[2], vf(tfar_limit)));
  }
  if constexpr (Robust) {
    const vf eps(node_widen);
    t0 = fnmadd<W>(abs<W>(t0), eps, t0);
    t1 = fmadd<W>(abs<W>(t1), eps, t1);
  }
  // The fast form's widening is folded into its per-ray constants (no multiply here): see the file comment.
  tnear = t0;
  return movemask<W>(t0 <= t1);
}

}  // namespace mq::detail
