// Exact orientation predicates: the filtered and the pure-expansion paths against exact integer arithmetic.
#include <doctest/doctest.h>

#include <cmath>

#include "math/predicates.hpp"
#include "support/scenes.hpp"

using namespace mq;
using detail::Point2;

namespace {

using i128 = __int128;

// Coordinates are integers below 2^22, so every float here is exact and the determinants fit in 128 bits.
int sign(i128 v) { return v > 0 ? 1 : (v < 0 ? -1 : 0); }

i128 det3(const long long a[3], const long long b[3], const long long c[3], const long long d[3]) {
  const i128 ax = a[0] - d[0], ay = a[1] - d[1], az = a[2] - d[2];
  const i128 bx = b[0] - d[0], by = b[1] - d[1], bz = b[2] - d[2];
  const i128 cx = c[0] - d[0], cy = c[1] - d[1], cz = c[2] - d[2];
  return ax * (by * cz - bz * cy) + bx * (cy * az - cz * ay) + cx * (ay * bz - az * by);
}

Vec3 to_vec(const long long p[3], float scale) { return {float(p[0]) * scale, float(p[1]) * scale, float(p[2]) * scale}; }

}  // namespace

TEST_CASE("predicates: orient3d is exact on near-coplanar integer points (1e5 cases, both paths)") {
  test::Rng rng(41);
  int zeros = 0;
  for (int i = 0; i < 100000; ++i) {
    long long a[3], b[3], c[3], d[3];
    const long long range = 1 << 20;
    for (int k = 0; k < 3; ++k) {
      a[k] = (long long)rng.below(range);
      b[k] = (long long)rng.below(range);
      c[k] = (long long)rng.below(range);
    }
    // d = a + (b - a) * s + (c - a) * t for small integers s, t, plus a perturbation of -1, 0 or 1 units:
    // exactly coplanar or barely off the plane.
    const long long s = (long long)rng.below(3), t = (long long)rng.below(3) - 1;
    for (int k = 0; k < 3; ++k) d[k] = a[k] + (b[k] - a[k]) * s + (c[k] - a[k]) * t + ((long long)rng.below(3) - 1) * (k == i % 3);
    const int want = sign(det3(a, b, c, d));
    zeros += want == 0;
    // Scaled by a power of two (exact) to exercise tiny and huge magnitudes.
    for (float scale : {1.0f, 0x1p-60f, 0x1p+60f}) {
      const Vec3 A = to_vec(a, scale), B = to_vec(b, scale), C = to_vec(c, scale), D = to_vec(d, scale);
      CHECK(detail::orient3d(A, B, C, D) == want);
      CHECK(detail::orient3d_exact(A, B, C, D) == want);
      CHECK(detail::orient3d(B, A, C, D) == -want);
    }
  }
  CHECK(zeros > 10000);
}

TEST_CASE("predicates: orient2d is exact, also across extreme exponent ranges") {
  test::Rng rng(42);
  for (int i = 0; i < 100000; ++i) {
    const long long ax = (long long)rng.below(1 << 22), ay = (long long)rng.below(1 << 22);
    const long long bx = (long long)rng.below(1 << 22), by = (long long)rng.below(1 << 22);
    const long long s = (long long)rng.below(5) - 2;
    const long long cx = ax + (bx - ax) * s + ((long long)rng.below(3) - 1), cy = ay + (by - ay) * s;
    const i128 det = i128(ax - cx) * (by - cy) - i128(ay - cy) * (bx - cx);
    const Point2 A{float(ax), float(ay)}, B{float(bx), float(by)}, C{float(cx), float(cy)};
    CHECK(detail::orient2d(A, B, C) == sign(det));
    CHECK(detail::orient2d_exact(A, B, C) == sign(det));
  }
  // Differences that are not exact in double: 1e30 next to 1e-30. The point (1e-30, 1e-30) is strictly left of
  // the line from (0, 0) to (1e30, 1e30 * (1 - 2^-24))... the exact path must agree with the symmetric versions.
  const Point2 a{0, 0}, b{1e30f, std::nextafter(1e30f, 0.0f)}, c{1e-30f, 1e-30f};
  const int o = detail::orient2d(a, b, c);
  CHECK(o == 1);
  CHECK(detail::orient2d(b, a, c) == -o);
  CHECK(detail::orient2d(c, a, b) == o);
  CHECK(detail::orient2d(b, c, a) == o);
  // Exactly collinear with a huge spread of magnitudes.
  CHECK(detail::orient2d({1e-30f, 1e-30f}, {1e30f, 1e30f}, {0x1p-100f, 0x1p-100f}) == 0);
  CHECK(detail::orient3d({1e-30f, 1e-30f, 0}, {1e30f, 1e30f, 0}, {0x1p-100f, 0, 5}, {0, 0x1p-100f, 5}) != 0);
  CHECK(detail::orient3d({1e-30f, 1e-30f, 1e30f}, {1e30f, 1e30f, 1e-30f}, {0x1p-100f, 0x1p-100f, 1}, {1e10f, 1e10f, 3}) == 0);
}
