// The double-SIMD reference distance of a leaf block (simd/point_triangle_exact.hpp): bitwise the scalar reference's
// squared distance (math/closest_triangle.cpp) on every lane, for well-shaped, thin, sliver and degenerate
// triangles, with points on corners, edges and faces, near and far, at every scale; and only the requested lanes'
// chunks are needed.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "bvh/triangle_block.hpp"
#include "math/closest_triangle.hpp"
#include "meshquery/meshquery.hpp"
#include "simd/point_triangle_exact.hpp"
#include "support/hard_triangles.hpp"
#include "support/scenes.hpp"
#include "support/width.hpp"

namespace {

using namespace mq::detail;
using mq::test::Width;
using mq::test::set_lane;

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

/// Every lane of blk at p against the scalar reference, bit for bit; returns the number of lanes checked.
/// `need`: the lanes asked for (the kernel skips the later regions when every asked lane is settled earlier).
template <int W>
int check_exact(const TriangleBlock<W>& blk, const mq::Triangle (&tri)[W], mq::Vec3 p, std::uint32_t need = (1u << W) - 1u) {
  alignas(64) double d2[W];
  exact_lane_distance2<W>(blk, DVec3(p), need, d2);
  for (int i = 0; i < W; ++i) {
    if ((need >> i & 1u) == 0) continue;
    const double r = closest_point_on_triangle_d(DVec3(p), DVec3(tri[i].v0), DVec3(tri[i].v1), DVec3(tri[i].v2)).dist2;
    CAPTURE(i);
    CAPTURE(r);
    CAPTURE(d2[i]);
    REQUIRE(same_bits(d2[i], r));
  }
  return W;
}

}  // namespace

TEST_CASE_TEMPLATE("closest exact: the block's double-SIMD distance is the scalar reference's, bitwise", T, Width<4>,
                   Width<8>) {
  constexpr int W = T::value;
  mq::test::Rng rng(31);
  int checked = 0;
  for (float scale : {1e-30f, 1e-12f, 1e-3f, 1.0f, 1e3f, 1e9f, 1e18f, 1e30f}) {
    for (float offset : {0.0f, 1e3f}) {
      CAPTURE(scale);
      CAPTURE(offset);
      for (int trial = 0; trial < 500; ++trial) {
        TriangleBlock<W> blk{};
        mq::Triangle tri[W];
        const mq::Vec3 o{offset * scale, -0.5f * offset * scale, 0.25f * offset * scale};
        for (int i = 0; i < W; ++i) {
          const mq::Triangle t = mq::test::hard_triangle(rng, o, scale, 7);
          tri[i] = t;
          set_lane(blk, i, t, std::uint32_t(i));
        }
        const mq::Triangle& t0 = tri[rng.below(W)];
        const float s = rng.uniform(0, 1), u = rng.uniform(0, 1 - s);
        const mq::Vec3 on = t0.v0 + (t0.v1 - t0.v0) * s + (t0.v2 - t0.v0) * u;
        mq::Vec3 p;
        switch (rng.below(7)) {
          case 0: p = on; break;
          case 1: p = on + rng.direction() * (1e-4f * scale); break;
          case 2: p = o + rng.direction() * (rng.uniform(1, 100) * scale); break;
          case 3: p = t0.v1; break;                                   // exactly a corner
          case 4: p = (t0.v0 + t0.v2) * 0.5f; break;                  // on an edge
          case 5: p = t0.v2 + rng.direction() * (rng.uniform(0, 1) * scale); break;
          default: p = on + mq::cross(t0.v1 - t0.v0, t0.v2 - t0.v0) * (1.0f / scale); break;  // above a face
        }
        if (!mq::is_finite(p)) continue;
        checked += check_exact<W>(blk, tri, p);
        const std::uint32_t one = 1u << rng.below(W);  // a single lane, and a random subset
        check_exact<W>(blk, tri, p, one);
        check_exact<W>(blk, tri, p, std::uint32_t(rng.below(1u << W)) | one);
      }
    }
  }
  MESSAGE("lanes checked bitwise: " << checked);
  CHECK(checked > 0);
}

TEST_CASE_TEMPLATE("closest exact: on a real mesh, every lane of every block at many points", T, Width<4>, Width<8>) {
  constexpr int W = T::value;
  mq::test::Rng rng(37);
  // Neighbouring triangles of a sphere share corners and edges: the ties the query decides by prim id.
  const mq::Mesh mesh = mq::test::sphere(12, 16);
  const std::size_t n = mesh.triangle_count();
  int checked = 0;
  for (int trial = 0; trial < 300; ++trial) {
    TriangleBlock<W> blk{};
    mq::Triangle tri[W];
    const std::size_t first = rng.below(std::uint32_t(n));
    for (int i = 0; i < W; ++i) {
      tri[i] = mesh.triangle(std::uint32_t((first + std::size_t(i)) % n));
      set_lane(blk, i, tri[i], std::uint32_t(i));
    }
    const mq::Vec3 p = rng.direction() * rng.uniform(0.0f, 2.5f);
    checked += check_exact<W>(blk, tri, p);
    checked += check_exact<W>(blk, tri, tri[rng.below(W)].v0);
    check_exact<W>(blk, tri, p, std::uint32_t(rng.below(1u << W)) | 1u);
  }
  CHECK(checked == 2 * 300 * W);
}

TEST_CASE_TEMPLATE("closest exact: the lanes that beat a best (dist2, prim), as the scalar rule decides", T, Width<4>,
                   Width<8>) {
  constexpr int W = T::value;
  mq::test::Rng rng(77);
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  const double pool[] = {0.0, 1.0, 1.0, 2.0, 0.5, inf, nan, 1e300, 1.0 + 0x1p-52};
  const std::uint32_t prims[] = {0u, 1u, 5u, 6u, 0x7FFFFFFFu, 0x80000000u, 0xFFFFFFFEu, mq::invalid_prim};
  for (int trial = 0; trial < 20000; ++trial) {
    TriangleBlock<W> blk{};
    alignas(64) double d[W];
    for (int i = 0; i < W; ++i) {
      d[i] = pool[rng.below(9)];
      blk.prim[i] = prims[rng.below(8)];
    }
    const double best2 = pool[rng.below(9)];
    const std::uint32_t best_prim = prims[rng.below(8)];
    const std::uint32_t lanes = std::uint32_t(rng.below(1u << W));
    std::uint32_t below = 0, equal = 0;
    lanes_below_or_equal<W>(d, lanes, best2, below, equal);
    const std::uint32_t better = below | (equal & prims_below<W>(blk, best_prim));
    for (int i = 0; i < W; ++i) {
      CAPTURE(i);
      const bool in = (lanes >> i) & 1u;
      CHECK(((below >> i) & 1u) == (in && d[i] < best2));
      CHECK(((equal >> i) & 1u) == (in && d[i] == best2));
      // Best<W>::offer's rule (query/closest_point.cpp).
      const bool wins = d[i] < best2 || (d[i] == best2 && blk.prim[i] < best_prim);
      CHECK(((better >> i) & 1u) == (in && wins));
    }
  }
}
