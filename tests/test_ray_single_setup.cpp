// The branch-free watertight setup of the single-ray batch loop (engine/src/query/ray_single_setup.hpp) against
// the scalar setup it replaces, WatertightRayV(make_valid_watertight_ray(r)), field by field and bitwise, on
// directions with tied |components| (the dominant-axis rule's ties), both signs, +-0 and denormal components, and
// random ones. The traversal answers through it are checked ray by ray in test_ray_kernels.cpp.
#include <doctest/doctest.h>

#include <bit>
#include <cstdint>
#include <random>
#include <vector>

#include "math/watertight.hpp"
#include "query/ray_single_setup.hpp"
#include "support/width.hpp"

using namespace mq;
using mq::test::Width;

namespace {

template <int W>
bool same_lanes(const detail::simd::vfloat<W>& a, const detail::simd::vfloat<W>& b) {
  for (int i = 0; i < W; ++i)
    if (std::bit_cast<std::uint32_t>(detail::simd::lane<W>(a, i)) !=
        std::bit_cast<std::uint32_t>(detail::simd::lane<W>(b, i)))
      return false;
  return true;
}

/// Directions from special components (every combination) and random ones; origins random, with 1e5 offsets.
std::vector<Ray> setup_rays() {
  const float special[] = {0.0f, -0.0f, 1e-40f, -1e-40f, 1e-30f, -1e-30f, 0.5f, -0.5f, 1.0f, -1.0f,
                           0.75f, -0.75f, 3e38f, -3e38f, 0x1p-127f, 1.0000001f, -0.99999994f};
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<Ray> rays;
  for (float x : special)
    for (float y : special)
      for (float z : special) {
        const float s = rays.size() % 3 == 0 ? 1e5f : 1.0f;
        rays.push_back(Ray{{u(rng) * s, u(rng), u(rng) * s}, {x, y, z}, rays.size() % 2 ? 0.0f : 0.25f, inf});
      }
  for (int i = 0; i < 20000; ++i) rays.push_back(Ray{{u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}, 0.0f, inf});
  return rays;
}

}  // namespace

TEST_CASE_TEMPLATE("branch-free watertight setup equals the scalar setup, bitwise", T, Width<4>, Width<8>) {
  constexpr int W = T::value;
  int checked = 0, wrong = 0;
  for (const Ray& r : setup_rays()) {
    if (!detail::ray_is_valid(r)) continue;
    const detail::WatertightRay w = detail::make_valid_watertight_ray(r);
    const detail::WatertightRayV<W> ref(w);
    const detail::WatertightRayV<W> v = detail::make_fast_watertight_ray<W>(r);
    const bool same = same_lanes<W>(v.org_x, ref.org_x) && same_lanes<W>(v.org_y, ref.org_y) &&
                      same_lanes<W>(v.org_z, ref.org_z) && same_lanes<W>(v.sx, ref.sx) &&
                      same_lanes<W>(v.sy, ref.sy) && same_lanes<W>(v.sz, ref.sz) &&
                      same_lanes<W>(v.tmin, ref.tmin) && v.off_x == ref.off_x && v.off_y == ref.off_y &&
                      v.off_z == ref.off_z && v.s == nullptr;
    if (!same && ++wrong <= 5)
      MESSAGE("ray d = (" << r.direction.x << ", " << r.direction.y << ", " << r.direction.z << "): kx ky kz = "
                          << w.kx << w.ky << w.kz << ", fast offsets " << v.off_x << " " << v.off_y << " "
                          << v.off_z);
    ++checked;
  }
  CHECK(wrong == 0);
  CHECK(checked > 20000);
}
