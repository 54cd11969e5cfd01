#pragma once
// Watertight ray/triangle intersection (Woop, Benthin, Wald 2013, "Watertight Ray/Triangle Intersection",
// JCGT 2(1)), split into a per-ray setup (WatertightRay, done once per ray) and a per-triangle test, so the SIMD
// kernels can mirror it lane by lane. This scalar version is the reference they are tested against.
//
// How it stays watertight. Every vertex is transformed into the ray's frame (translate to the origin, permute so
// the dominant direction axis is z, shear so the direction is +z) by one fixed per-vertex expression, so a vertex
// shared by two triangles gets bit-identical 2D coordinates in both. The three 2D edge functions are signed areas
// of those coordinates; two triangles sharing an edge evaluate the same determinant with opposite sign. We make the
// SIGN of each edge function exact: the float value is trusted only when it exceeds a rounding-error bound
// (valid with or without FMA contraction, which g++ -march=native applies), otherwise all three are recomputed in
// double, where the products of floats are exact and one rounding keeps the sign (and exact zeros). The paper's
// fallback ("redo in double when an edge function is exactly 0") assumes no FMA contraction; ours does not.
//
// Policy. Both triangles sharing a crossed edge may report a hit (edge functions of 0 count as inside), with t
// from their own planes. A triangle whose projected signed area (det = U + V + W) is 0 is never hit: this covers
// every triangle with two coincident vertices. Front and back faces both hit (no culling).
#include <cfloat>
#include <cmath>

#include "meshquery/types.hpp"

namespace mq::detail {

/// Per-ray constants of the watertight test. 40 bytes.
struct WatertightRay {
  Vec3 origin;
  int kx = 0, ky = 1, kz = 2;  ///< axis permutation: kz = dominant |direction| axis, (kx, ky) keep the winding
  float sx = 0, sy = 0, sz = 0;  ///< shear: sx = d[kx]/d[kz], sy = d[ky]/d[kz], sz = 1/d[kz]
  float tmin = 0, tmax = inf;
  bool valid = false;  ///< false: the ray never hits (NaN/inf origin or direction, zero direction, bad t-range)
};

/// True when `r` can hit anything: finite origin and direction, tmin <= tmax (neither NaN), and a nonzero
/// direction. A direction whose largest |component| is below 1/FLT_MAX (so 1/d overflows) counts as zero.
inline bool ray_is_valid(const Ray& r) {
  const Vec3 d = r.direction;
  if (!is_finite(r.origin) || !is_finite(d)) return false;
  const float ax = std::fabs(d.x), ay = std::fabs(d.y), az = std::fabs(d.z);
  const float m = ax > ay ? (ax > az ? ax : az) : (ay > az ? ay : az);  // no NaN here: plain compares suffice
  return m * FLT_MAX >= 1.0f && r.tmin <= r.tmax;
}

/// The per-ray setup of a ray already known to be valid (ray_is_valid). Always inlined: the SIMD traversal loops
/// make it lazily, at the first leaf, and must not contain a call.
[[gnu::always_inline]] inline WatertightRay make_valid_watertight_ray(const Ray& r) {
  WatertightRay w;
  w.origin = r.origin;
  w.tmin = r.tmin;
  w.tmax = r.tmax;
  w.valid = true;
  const Vec3 d = r.direction;
  const float ax = std::fabs(d.x), ay = std::fabs(d.y), az = std::fabs(d.z);
  w.kz = (ax > ay) ? (ax > az ? 0 : 2) : (ay > az ? 1 : 2);
  w.kx = (w.kz + 1) % 3;
  w.ky = (w.kx + 1) % 3;
  if (d[w.kz] < 0.0f) {  // swap to preserve the winding of the triangles
    int tmp = w.kx;
    w.kx = w.ky;
    w.ky = tmp;
  }
  w.sx = d[w.kx] / d[w.kz];
  w.sy = d[w.ky] / d[w.kz];
  w.sz = 1.0f / d[w.kz];  // finite: ray_is_valid bounds |d[kz]| below
  return w;
}

/// The per-ray setup; `valid` false (and nothing else set) for a ray that can hit nothing.
inline WatertightRay make_watertight_ray(const Ray& r) {
  if (!ray_is_valid(r)) {
    WatertightRay w;
    w.origin = r.origin;
    w.tmin = r.tmin;
    w.tmax = r.tmax;
    return w;
  }
  return make_valid_watertight_ray(r);
}

/// A vertex in the ray's sheared frame: (x, y) in the plane orthogonal to the ray, z = the vertex's permuted depth
/// (not yet scaled by sz). Explicit fma so every caller computes bit-identical coordinates.
struct ShearedVertex {
  float x, y, z;
};

inline ShearedVertex shear_vertex(const WatertightRay& w, Vec3 v) {
  const Vec3 a = v - w.origin;
  const float az = a[w.kz];
  return {std::fma(-w.sx, az, a[w.kx]), std::fma(-w.sy, az, a[w.ky]), az};
}

/// Barycentric hit on one triangle: P = (1-u-v)*v0 + u*v1 + v*v2 at ray parameter t.
struct TriangleHitT {
  float t, u, v;
};

/// 2D edge function p.x*q.y - p.y*q.x in float; `certain` is false when its sign is not guaranteed.
inline float edge_function(float px, float py, float qx, float qy, bool& certain) {
  const float a = px * qy, b = py * qx;
  const float e = a - b;
  // |e - exact| <= 2^-23 * (|a| + |b|) (+ underflow), with or without FMA contraction; 4x margin.
  constexpr float k = 4.0f * FLT_EPSILON;
  certain = certain && (std::fabs(e) > k * (std::fabs(a) + std::fabs(b)) + FLT_MIN);
  return e;
}

/// The per-triangle part. Returns true and fills `hit` when the ray hits triangle (v0, v1, v2) at
/// t in [w.tmin, tmax] (inclusive). Pass tmax = w.tmax, or a closer hit's t to shrink the interval.
inline bool intersect_watertight(const WatertightRay& w, Vec3 v0, Vec3 v1, Vec3 v2, float tmax, TriangleHitT& hit) {
  const ShearedVertex A = shear_vertex(w, v0), B = shear_vertex(w, v1), C = shear_vertex(w, v2);
  bool certain = true;
  float U = edge_function(C.x, C.y, B.x, B.y, certain);  // weight of v0
  float V = edge_function(A.x, A.y, C.x, C.y, certain);  // weight of v1
  float W = edge_function(B.x, B.y, A.x, A.y, certain);  // weight of v2
  if (certain) {
    if ((U < 0.0f || V < 0.0f || W < 0.0f) && (U > 0.0f || V > 0.0f || W > 0.0f)) return false;
    const float det = U + V + W;  // nonzero: same-signed terms, each > FLT_MIN in magnitude
    const float T = w.sz * (U * A.z + V * B.z + W * C.z);
    // Overflow (coordinates beyond ~1e12 relative to the origin) falls through to double.
    if (std::fabs(T) < FLT_MAX && std::fabs(det) < FLT_MAX) {
      const float t = T / det;
      if (!(t >= w.tmin && t <= tmax) || !std::isfinite(t)) return false;  // also rejects NaN
      hit = {t, V / det, W / det};
      return true;
    }
  }
  // Double fallback: float*float products are exact in double, one rounding keeps the sign. Also taken when the
  // float path overflows; the float signs of a "certain" path equal these exact signs, so nothing changes there.
  const double Ud = double(C.x) * B.y - double(C.y) * B.x;
  const double Vd = double(A.x) * C.y - double(A.y) * C.x;
  const double Wd = double(B.x) * A.y - double(B.y) * A.x;
  if ((Ud < 0.0 || Vd < 0.0 || Wd < 0.0) && (Ud > 0.0 || Vd > 0.0 || Wd > 0.0)) return false;
  const double det = Ud + Vd + Wd;
  if (det == 0.0 || !std::isfinite(det)) return false;
  const double T = double(w.sz) * (Ud * A.z + Vd * B.z + Wd * C.z);
  const float t = float(T / det);
  if (!(t >= w.tmin && t <= tmax) || !std::isfinite(t)) return false;
  hit = {t, float(Vd / det), float(Wd / det)};
  return true;
}

}  // namespace mq::detail
