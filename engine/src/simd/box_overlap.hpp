#pragma once
// Box-box overlap of one box against W SoA boxes in one SIMD test, and the conservative transform of W SoA boxes
// by an affine map: the node tests of the simultaneous BVH-BVH traversal (mesh-mesh queries).
#include <cfloat>
#include <cstdint>

#include "meshquery/types.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {

/// W boxes as structure of arrays (lane i: [lo_x[i], hi_x[i]] x ...). Empty lanes have lo > hi.
template <int W>
struct alignas(64) WideBoxes {
  float lo_x[W], lo_y[W], lo_z[W];
  float hi_x[W], hi_y[W], hi_z[W];
};

/// Bit i set <=> box i and `box` overlap (closed boxes: touching counts). Lanes with lo > hi never overlap.
template <int W>
inline std::uint32_t overlap_bits(const float* lo_x, const float* lo_y, const float* lo_z, const float* hi_x,
                                  const float* hi_y, const float* hi_z, const Aabb& box) {
  using V = simd::vfloat<W>;
  using simd::load;
  const auto m = (load<W>(lo_x) <= V(box.hi.x)) & (load<W>(hi_x) >= V(box.lo.x)) &
                 (load<W>(lo_y) <= V(box.hi.y)) & (load<W>(hi_y) >= V(box.lo.y)) &
                 (load<W>(lo_z) <= V(box.hi.z)) & (load<W>(hi_z) >= V(box.lo.z));
  return simd::movemask<W>(m);
}

/// The boxes lo..hi mapped by `m` (row-major affine), as axis-aligned boxes that contain the image of every point
/// of the input boxes even after float rounding of Transform::apply_point: centre c' = M c + t, half extent
/// e' = |M| e (Arvo 1990, "Transforming axis-aligned bounding boxes"), both widened by 8 ulp of the magnitudes
/// involved. Empty input lanes (lo = +inf, hi = -inf) stay empty (their centre is NaN, so no comparison accepts
/// them).
template <int W>
inline void transform_boxes(const float* lo_x, const float* lo_y, const float* lo_z, const float* hi_x,
                            const float* hi_y, const float* hi_z, const Transform& m, WideBoxes<W>& out) {
  using V = simd::vfloat<W>;
  using simd::load;
  const V half(0.5f), eps(8.0f * FLT_EPSILON);
  const V cx = (load<W>(lo_x) + load<W>(hi_x)) * half, ex = (load<W>(hi_x) - load<W>(lo_x)) * half;
  const V cy = (load<W>(lo_y) + load<W>(hi_y)) * half, ey = (load<W>(hi_y) - load<W>(lo_y)) * half;
  const V cz = (load<W>(lo_z) + load<W>(hi_z)) * half, ez = (load<W>(hi_z) - load<W>(lo_z)) * half;
  const V ax = simd::abs<W>(cx) + ex, ay = simd::abs<W>(cy) + ey, az = simd::abs<W>(cz) + ez;
  float* lo[3] = {out.lo_x, out.lo_y, out.lo_z};
  float* hi[3] = {out.hi_x, out.hi_y, out.hi_z};
  for (int r = 0; r < 3; ++r) {
    const V m0(m.m[r][0]), m1(m.m[r][1]), m2(m.m[r][2]), t(m.m[r][3]);
    const V a0(std::fabs(m.m[r][0])), a1(std::fabs(m.m[r][1])), a2(std::fabs(m.m[r][2]));
    const V c = m0 * cx + m1 * cy + m2 * cz + t;
    const V e = a0 * ex + a1 * ey + a2 * ez;
    const V pad = eps * (a0 * ax + a1 * ay + a2 * az + simd::abs<W>(t)) + V(FLT_MIN);
    simd::store<W>(lo[r], c - e - pad);
    simd::store<W>(hi[r], c + e + pad);
  }
}

}  // namespace mq::detail
