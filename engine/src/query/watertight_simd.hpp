#pragma once
// The watertight ray/triangle test (Woop, Benthin, Wald 2013, JCGT 2(1)) on a TriangleBlock<W>: one ray, W
// triangles at once. It mirrors math/watertight.hpp (intersect_watertight) operation by operation -- the same
// explicit fma in the shear, the same unfused products, sums and divisions in the same order (the project builds
// with -ffp-contract=off) -- so every lane computes bitwise the t, u, v of the scalar reference. Lanes whose edge
// functions have an uncertain sign (the ray passes within rounding error of an edge or vertex) are redone by the
// scalar function itself, which recomputes them in double; that keeps the result bitwise identical too.
#include <cfloat>
#include <new>
#include <cstdint>

#include "bvh/triangle_block.hpp"
#include "math/watertight.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {

/// WatertightRay broadcast to W lanes, plus the offsets of the permuted axes inside a TriangleBlock<W>.
template <int W>
struct WatertightRayV {
  using vf = simd::vfloat<W>;
  vf org_x, org_y, org_z;  ///< origin, permuted: org_x = origin[kx], ...
  vf sx, sy, sz;
  vf tmin;
  int off_x, off_y, off_z;  ///< kx * W, ky * W, kz * W: float offsets of the permuted axes of v0 (v1: +3W, v2: +6W)
  const WatertightRay* s = nullptr;

  WatertightRayV() = default;  // unset: assign before use
  explicit WatertightRayV(const WatertightRay& w)
      : org_x(w.origin[w.kx]),
        org_y(w.origin[w.ky]),
        org_z(w.origin[w.kz]),
        sx(w.sx),
        sy(w.sy),
        sz(w.sz),
        tmin(w.tmin),
        off_x(w.kx * W),
        off_y(w.ky * W),
        off_z(w.kz * W),
        s(&w) {}
};

/// The watertight setup of one ray, made on first use: most rays of a typical batch reach no leaf at all (they
/// miss the mesh's boxes), so the shear setup (three divisions, a branchy axis choice) is left until a leaf.
template <int W>
class LazyWatertightRay {
 public:
  explicit LazyWatertightRay(const Ray& r) : ray_(&r) {}  // w_ and v_ stay unset until get()
  /// From an existing setup (packet kernels already made it).
  explicit LazyWatertightRay(const WatertightRay& w) : ray_(nullptr) { set(w); }
  LazyWatertightRay(const LazyWatertightRay&) = delete;
  LazyWatertightRay& operator=(const LazyWatertightRay&) = delete;

  /// Precondition: the ray is valid (ray_is_valid).
  [[gnu::always_inline]] const WatertightRayV<W>& get() {
    if (ray_) {
      set(make_valid_watertight_ray(*ray_));
      ray_ = nullptr;
    }
    return v_;
  }

 private:
  // Starts the lifetimes of w_ and v_ (both trivially destructible).
  [[gnu::always_inline]] void set(const WatertightRay& w) {
    ::new (static_cast<void*>(&w_)) WatertightRay(w);
    ::new (static_cast<void*>(&v_)) WatertightRayV<W>(w_);
  }

  const Ray* ray_;
  // In unions so that constructing from a Ray writes nothing else (most rays never reach a leaf).
  union {
    WatertightRay w_;
  };
  union {
    WatertightRayV<W> v_;
  };
};

/// The hits of one ray on one block: bit i of `mask` set <=> lane i is hit at t[i], with barycentrics
/// u = u_num[i] / den[i], v = v_num[i] / den[i] (the divisions are left to the one lane that wins; lanes decided
/// by the scalar fallback carry their final u, v over den = 1).
template <int W>
struct BlockHits {
  std::uint32_t mask = 0;
  std::uint32_t uncertain = 0;  ///< Careful = false only: lanes left undecided (see intersect_block)
  simd::vfloat<W> t, u_num, v_num, den;

  float u(int i) const { return simd::lane<W>(u_num, i) / simd::lane<W>(den, i); }
  float v(int i) const { return simd::lane<W>(v_num, i) / simd::lane<W>(den, i); }
};

namespace watertight_detail {

/// One vertex array triple (x, y, z at `base`) in the ray's sheared frame; mirrors shear_vertex.
template <int W>
inline void shear(const WatertightRayV<W>& r, const float* base, simd::vfloat<W>& x, simd::vfloat<W>& y,
                  simd::vfloat<W>& z) {
  using namespace simd;
  const vfloat<W> ax = load<W>(base + r.off_x) - r.org_x;
  const vfloat<W> ay = load<W>(base + r.off_y) - r.org_y;
  z = load<W>(base + r.off_z) - r.org_z;
  x = fmadd<W>(-r.sx, z, ax);
  y = fmadd<W>(-r.sy, z, ay);
}

/// Mirrors edge_function: e = p.x*q.y - p.y*q.x, `certain` lanes cleared where its sign is not guaranteed.
template <int W>
inline simd::vfloat<W> edge(const simd::vfloat<W>& px, const simd::vfloat<W>& py, const simd::vfloat<W>& qx,
                            const simd::vfloat<W>& qy, simd::vmask<W>& certain) {
  using namespace simd;
  const vfloat<W> a = px * qy, b = py * qx;
  const vfloat<W> e = a - b;
  const vfloat<W> k(4.0f * FLT_EPSILON);
  certain = certain & (abs<W>(e) > k * (abs<W>(a) + abs<W>(b)) + vfloat<W>(FLT_MIN));
  return e;
}

/// Bit i set <=> the sign bits of U, V, W differ in lane i. On the lanes where all three are `certain` (edge()),
/// this is exactly the reference's mixed-sign test (some < 0 and some > 0): a certain edge value is finite and
/// nonzero (|e| > FLT_MIN; NaN and inf fail the bound), so its sign bit is its sign. 3 operations instead of 12.
template <int W>
inline std::uint32_t mixed_signs(const simd::vfloat<W>& U, const simd::vfloat<W>& V, const simd::vfloat<W>& Wt) {
  return simd::sign_bits<W>((U ^ V) | (U ^ Wt));
}

}  // namespace watertight_detail

/// Intersects the ray with the W triangles of `block` for t in [w.tmin, tmax] (inclusive); padding lanes
/// (prim == invalid_prim) never hit. AnyHit: returns as soon as one lane is known to hit (t, u, v of the others
/// unspecified).
/// Careful = true decides every lane, calling the scalar reference for the rare uncertain ones. Careful = false
/// never calls out (so a traversal loop around it keeps its registers): it decides the certain lanes only and
/// reports the uncertain ones in `uncertain`; the caller must then redo the ray with Careful = true. `mask` then
/// holds only certain hits.
template <int W, bool AnyHit = false, bool Careful = true>
[[gnu::always_inline]] inline BlockHits<W> intersect_block(const WatertightRayV<W>& r, const TriangleBlock<W>& block, float tmax) {
  using namespace simd;
  using vf = vfloat<W>;
  vf ax, ay, az, bx, by, bz, cx, cy, cz;
  watertight_detail::shear<W>(r, block.v0_x, ax, ay, az);
  watertight_detail::shear<W>(r, block.v1_x, bx, by, bz);
  watertight_detail::shear<W>(r, block.v2_x, cx, cy, cz);
  const vmask<W> valid = as_fmask<W>(load_int<W>(block.prim) != vint<W>(-1));

  vmask<W> certain = valid;
  const vf U = watertight_detail::edge<W>(cx, cy, bx, by, certain);  // weight of v0
  const vf V = watertight_detail::edge<W>(ax, ay, cx, cy, certain);  // weight of v1
  const vf Wt = watertight_detail::edge<W>(bx, by, ax, ay, certain);  // weight of v2
  const std::uint32_t certain_bits = movemask<W>(certain);
  const std::uint32_t same_sign = certain_bits & ~watertight_detail::mixed_signs<W>(U, V, Wt);
  std::uint32_t redo = movemask<W>(valid) & ~certain_bits;
  BlockHits<W> out;
  if ((same_sign | redo) == 0) return out;  // the common case: the ray passes beside all W

  const vf zero(0.0f);
  const vf det = U + V + Wt;
  const vf T = r.sz * (U * az + V * bz + Wt * cz);
  const vf t = T / det;
  // As the reference: a lane whose T or det overflows float is decided in double (redone below), and a t that is
  // not finite is no hit (T / det can overflow though both are finite).
  const std::uint32_t overflow =
      same_sign & ~movemask<W>((abs<W>(T) < vf(FLT_MAX)) & (abs<W>(det) < vf(FLT_MAX)));
  redo |= overflow;
  out.mask = (same_sign & ~overflow) &
             movemask<W>((det != zero) & (t >= r.tmin) & (t <= vf(tmax)) & (abs<W>(t) < vf(inf)));
  if constexpr (AnyHit) {
    if (out.mask) return out;
  } else {
    out.t = t;
    out.u_num = V;
    out.v_num = Wt;
    out.den = det;
  }
  if (redo == 0) return out;
  if constexpr (!Careful) {
    out.uncertain = redo;
    return out;
  }

  // Rare: the ray passes within rounding error of an edge or vertex of these lanes; the scalar reference
  // decides them (in double). Writing lanes back through memory is fine at this frequency.
  alignas(64) float ts[W], us[W], vs[W], ds[W];
  if constexpr (!AnyHit) {
    store<W>(ts, out.t);
    store<W>(us, out.u_num);
    store<W>(vs, out.v_num);
    store<W>(ds, out.den);
  }
  for (; redo; redo = clear_first(redo)) {
    const int i = first_bit(redo);
    const Vec3 v0{block.v0_x[i], block.v0_y[i], block.v0_z[i]};
    const Vec3 v1{block.v1_x[i], block.v1_y[i], block.v1_z[i]};
    const Vec3 v2{block.v2_x[i], block.v2_y[i], block.v2_z[i]};
    TriangleHitT h;
    if (intersect_watertight(*r.s, v0, v1, v2, tmax, h)) {
      out.mask |= 1u << i;
      if constexpr (AnyHit) return out;
      ts[i] = h.t;
      us[i] = h.u;
      vs[i] = h.v;
      ds[i] = 1.0f;
    }
  }
  if constexpr (!AnyHit) {
    out.t = load<W>(ts);
    out.u_num = load<W>(us);
    out.v_num = load<W>(vs);
    out.den = load<W>(ds);
  }
  return out;
}

}  // namespace mq::detail
