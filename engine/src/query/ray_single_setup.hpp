#pragma once
// The watertight per-ray setup of the single-ray batch loop's fast pass, without a branch.
//
// make_valid_watertight_ray (math/watertight.hpp) picks the dominant axis kz and the winding-preserving (kx, ky)
// with compares and branches, and WatertightRayV's constructor reads origin[kx], origin[ky], origin[kz] through
// Vec3::operator[], a chain of ternaries; for incoherent rays each of those is a coin toss, and the compiled
// branches mispredicted on most rays that reach a leaf. Here the same choices come from tables indexed by the
// compare bits and the components from indexed loads, so the per-ray cost no longer depends on the direction.
// The result is bitwise what WatertightRayV(make_valid_watertight_ray(r)) holds, except `s` (null): it serves
// only the fast pass (intersect_block<W, AnyHit, false> never reads `s`; a ray meeting an uncertain lane is
// answered again by the per-ray kernel, which makes the scalar setup).
// The batch loop makes it at the start of each ray (EagerWatertightRay), not at the first leaf.
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <new>

#include "query/watertight_simd.hpp"

namespace mq::detail {

namespace setup_detail {

/// kz from the compare bits c1 = |dx| > |dy|, c2 = |dx| > |dz|, c3 = |dy| > |dz| (bit 0, 1, 2 of the index):
/// kz = c1 ? (c2 ? 0 : 2) : (c3 ? 1 : 2), the rule of make_valid_watertight_ray.
inline constexpr std::array<std::uint8_t, 8> dominant_axis = [] {
  std::array<std::uint8_t, 8> t{};
  for (int i = 0; i < 8; ++i) {
    const bool c1 = i & 1, c2 = i & 2, c3 = i & 4;
    t[i] = static_cast<std::uint8_t>(c1 ? (c2 ? 0 : 2) : (c3 ? 1 : 2));
  }
  return t;
}();

/// (kx, ky) for kz and the sign of d[kz] (index 2 * kz + negative): kx = kz + 1, ky = kx + 1 (mod 3), swapped
/// when d[kz] < 0 to keep the triangles' winding.
inline constexpr std::array<std::array<std::uint8_t, 2>, 6> other_axes = [] {
  std::array<std::array<std::uint8_t, 2>, 6> t{};
  for (int kz = 0; kz < 3; ++kz)
    for (int neg = 0; neg < 2; ++neg) {
      const int kx = (kz + 1) % 3, ky = (kx + 1) % 3;
      t[2 * kz + neg] = {static_cast<std::uint8_t>(neg ? ky : kx), static_cast<std::uint8_t>(neg ? kx : ky)};
    }
  return t;
}();

}  // namespace setup_detail

/// WatertightRayV(make_valid_watertight_ray(r)) without branches, `s` left null (see the file comment).
/// Precondition: r is valid (ray_is_valid), so the dominant |d[kz]| is nonzero and its sign bit is its sign.
template <int W>
[[gnu::always_inline]] inline WatertightRayV<W> make_fast_watertight_ray(const Ray& r) {
  using vf = simd::vfloat<W>;
  WatertightRayV<W> v;
  float o[3], d[3];
  std::memcpy(o, &r.origin, sizeof o);
  std::memcpy(d, &r.direction, sizeof d);
  const float ax = std::fabs(d[0]), ay = std::fabs(d[1]), az = std::fabs(d[2]);
  const unsigned c = static_cast<unsigned>(ax > ay) | static_cast<unsigned>(ax > az) << 1 |
                     static_cast<unsigned>(ay > az) << 2;
  const int kz = setup_detail::dominant_axis[c];
  const unsigned neg = std::bit_cast<std::uint32_t>(d[kz]) >> 31;  // d[kz] != 0: the sign bit is d[kz] < 0
  const std::array<std::uint8_t, 2>& xy = setup_detail::other_axes[2 * kz + neg];
  const int kx = xy[0], ky = xy[1];
  v.org_x = vf(o[kx]);
  v.org_y = vf(o[ky]);
  v.org_z = vf(o[kz]);
  v.sx = vf(d[kx] / d[kz]);
  v.sy = vf(d[ky] / d[kz]);
  v.sz = vf(1.0f / d[kz]);
  v.tmin = vf(r.tmin);
  v.off_x = kx * W;
  v.off_y = ky * W;
  v.off_z = kz * W;
  v.s = nullptr;
  return v;
}

/// The fast pass's watertight setup, made with the ray's box constants rather than lazily at its first leaf as
/// LazyWatertightRay does: no branch at the first leaf, and the work (three divisions, table loads) overlaps the
/// first node loads instead of delaying the first leaf test. Rays that reach no leaf pay it for nothing, which
/// costs less than it saves (see ray_batch1.hpp). For trace1_step with Careful = false only (`s` is null).
template <int W>
class EagerWatertightRay {
 public:
  explicit EagerWatertightRay(const Ray& r) : v_(make_fast_watertight_ray<W>(r)) {}
  EagerWatertightRay(const EagerWatertightRay&) = delete;
  EagerWatertightRay& operator=(const EagerWatertightRay&) = delete;
  [[gnu::always_inline]] const WatertightRayV<W>& get() const { return v_; }

 private:
  WatertightRayV<W> v_;
};

}  // namespace mq::detail
