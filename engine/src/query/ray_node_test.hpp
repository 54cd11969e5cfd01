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
//    and tfar are widened by |t| * 2^-20 after the reductions (two FMAs per node, not per slab).
// Rays the FMA form cannot represent (a zero or denormal direction component: 1/d = inf; org * rdir overflowing)
// use the robust form t = (plane - org) * rdir with rdir = +-inf, where 0 * inf = NaN (ray in a slab's plane) is
// dropped by NaN-ignoring min/max (Williams et al. 2005, "An Efficient and Robust Ray-Box Intersection
// Algorithm"): exact semantics for axis-parallel rays, at one extra subtract per slab.
#include <cmath>
#include <cstdint>

#include "bvh/wide_node.hpp"
#include "meshquery/types.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {

/// Scalar per-ray constants of the box test. `robust` selects the subtract-then-multiply form.
struct NodeRay {
  float org[3];
  float rdir[3];
  float c_near[3], c_far[3];  ///< fast form: org * rdir +- pad
  int near_off[3], far_off[3];  ///< float offsets of the near / far plane arrays inside a WideNode<W>, per axis
  float tmin, tmax;
  bool robust;
};

/// Relative widening of tnear / tfar (8 ulp of 1.0).
inline constexpr float node_widen = 1.0f / (1 << 20);

/// Precomputes NodeRay for a valid ray (see ray_is_valid) and node width W.
template <int W>
inline NodeRay make_node_ray(const Ray& r) {
  NodeRay n;
  const float d[3] = {r.direction.x, r.direction.y, r.direction.z};
  const float o[3] = {r.origin.x, r.origin.y, r.origin.z};
  n.robust = false;
  for (int k = 0; k < 3; ++k) {
    n.org[k] = o[k];
    n.rdir[k] = 1.0f / d[k];  // +-inf for +-0
    const float c = o[k] * n.rdir[k];
    const float pad = std::fabs(c) * node_widen;
    n.c_near[k] = c + pad;
    n.c_far[k] = c - pad;
    // Octant: a positive (or +0) direction enters through lo and leaves through hi. Offsets: lo_x = 0, lo_y = W,
    // lo_z = 2W, hi_x = 3W, ...
    const bool neg = std::signbit(d[k]);
    n.near_off[k] = (neg ? 3 + k : k) * W;
    n.far_off[k] = (neg ? k : 3 + k) * W;
    if (!std::isfinite(n.rdir[k]) || !(std::fabs(c) + 2.0f * pad < 1e37f)) n.robust = true;
  }
  n.tmin = r.tmin;
  n.tmax = r.tmax;
  return n;
}

/// NodeRay broadcast to W lanes.
template <int W>
struct NodeRayV {
  using vf = simd::vfloat<W>;
  vf org[3], rdir[3], c_near[3], c_far[3];
  vf tmin;
  const NodeRay* s;

  explicit NodeRayV(const NodeRay& n) : tmin(n.tmin), s(&n) {
    for (int k = 0; k < 3; ++k) {
      org[k] = vf(n.org[k]);
      rdir[k] = vf(n.rdir[k]);
      c_near[k] = vf(n.c_near[k]);
      c_far[k] = vf(n.c_far[k]);
    }
  }
};

/// Tests the ray against the W child boxes of `node` within [ray.tmin, tfar_limit] (inclusive). Returns the bit
/// set of children hit; `tnear` receives each child's (widened) entry distance. Empty lanes never hit.
template <int W, bool Robust>
inline std::uint32_t intersect_node(const WideNode<W>& node, const NodeRayV<W>& r, float tfar_limit,
                                    simd::vfloat<W>& tnear) {
  using namespace simd;
  using vf = vfloat<W>;
  const float* base = node.lo_x;
  const NodeRay& s = *r.s;
  vf tn[3], tf[3];
  for (int k = 0; k < 3; ++k) {
    const vf pn = load<W>(base + s.near_off[k]), pf = load<W>(base + s.far_off[k]);
    if constexpr (Robust) {
      tn[k] = (pn - r.org[k]) * r.rdir[k];
      tf[k] = (pf - r.org[k]) * r.rdir[k];
    } else {
      tn[k] = fmsub<W>(pn, r.rdir[k], r.c_near[k]);
      tf[k] = fmsub<W>(pf, r.rdir[k], r.c_far[k]);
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
  const vf eps(node_widen);
  t0 = fmadd<W>(-abs<W>(t0), eps, t0);
  t1 = fmadd<W>(abs<W>(t1), eps, t1);
  tnear = t0;
  return movemask<W>(t0 <= t1);
}

}  // namespace mq::detail
