#pragma once
// Leaf blocks of hard triangles for the closest-point kernel tests (test_closest_lanes, test_closest_traversal,
// test_closest_exact): random corners in a cube, made slivers, degenerate or thin on request.
#include <cmath>
#include <cstdint>

#include "bvh/triangle_block.hpp"
#include "meshquery/meshquery.hpp"
#include "support/scenes.hpp"

namespace mq::test {

/// Fills lane i of a block with triangle t and prim id `prim`.
template <int W>
void set_lane(detail::TriangleBlock<W>& b, int i, const Triangle& t, std::uint32_t prim) {
  b.v0_x[i] = t.v0.x, b.v0_y[i] = t.v0.y, b.v0_z[i] = t.v0.z;
  b.v1_x[i] = t.v1.x, b.v1_y[i] = t.v1.y, b.v1_z[i] = t.v1.z;
  b.v2_x[i] = t.v2.x, b.v2_y[i] = t.v2.y, b.v2_z[i] = t.v2.z;
  b.prim[i] = prim;
}

inline float max_abs(Vec3 a) { return std::fmax(std::fabs(a.x), std::fmax(std::fabs(a.y), std::fabs(a.z))); }

/// A triangle with corners uniform in the cube o + [-scale, scale]^3, then of a kind drawn from the first `kinds`
/// (1..7): 0 as drawn, 1 a sliver, 2 a = b, 3 collinear, 4 b = c, 5 a point, 6 thin (c near the middle of ab).
inline Triangle hard_triangle(Rng& rng, Vec3 o, float scale, int kinds) {
  auto corner = [&] { return o + Vec3{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)} * scale; };
  Triangle t{corner(), corner(), corner()};
  const int kind = int(rng.below(std::uint64_t(kinds)));
  if (kind == 1) t.v2 = t.v0 + (t.v1 - t.v0) * rng.uniform(0, 1) + Vec3{0, 1e-6f * scale, 0};
  if (kind == 2) t.v1 = t.v0;
  if (kind == 3) t.v2 = t.v0 + (t.v1 - t.v0) * 2.0f;
  if (kind == 4) t.v2 = t.v1;
  if (kind == 5) t = {t.v0, t.v0, t.v0};
  if (kind == 6) t.v2 = t.v0 + (t.v1 - t.v0) * 0.5f + rng.direction() * (1e-7f * scale);
  return t;
}

}  // namespace mq::test
