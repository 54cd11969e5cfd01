// The closest-point leaf filter (query/closest_lanes.hpp): a lower bound of each lane's distance up to the
// traversal's slack, on well-shaped, thin, sliver and degenerate triangles, points on, near and far, at every scale;
// never NaN; and the same closest points as the naive scene through the BVH on meshes made of such triangles.
#include <doctest/doctest.h>

#include <cfloat>
#include <cmath>
#include <cstdint>
#include <vector>

#include "bvh/triangle_block.hpp"
#include "math/closest_triangle.hpp"
#include "meshquery/meshquery.hpp"
#include "query/closest_lanes.hpp"
#include "support/hard_triangles.hpp"
#include "support/scenes.hpp"
#include "support/width.hpp"

namespace {

using namespace mq::detail;
using mq::test::Width;
using mq::test::max_abs;
using mq::test::set_lane;

/// Checks every lane of blk against the reference at p; returns the largest overestimate as a fraction of the slack.
template <int W>
double check_block(const TriangleBlock<W>& blk, const mq::Triangle (&tri)[W], mq::Vec3 p) {
  alignas(64) float d2[W];
  std::uint32_t thin = 0;
  simd::store<W>(d2, closest_lane_distance2<W>(blk, p, thin));
  const bool fallback = thin == (1u << W) - 1u;  // the edge-and-plane kernel (or every lane thin)
  double worst = -1e300;
  for (int i = 0; i < W; ++i) {
    CAPTURE(i);
    if (!fallback && (thin >> i & 1u) != 0) CHECK(d2[i] == 0.0f);  // the lanes reported thin are the ones given 0
    const TrianglePointD r = closest_point_on_triangle_d(DVec3(p), DVec3(tri[i].v0), DVec3(tri[i].v1), DVec3(tri[i].v2));
    const float m = std::fmax(max_abs(p), std::fmax(max_abs(tri[i].v0), std::fmax(max_abs(tri[i].v1), max_abs(tri[i].v2))));
    const double slack = 1024.0 * FLT_EPSILON * m + 0x1p-60;  // closest_slack
    REQUIRE_FALSE(std::isnan(d2[i]));
    CHECK(d2[i] >= 0.0f);
    if (std::isinf(d2[i])) {
      CHECK(r.dist2 > 0.99 * FLT_MAX);  // only squared distances beyond float's range
      continue;
    }
    const double over = std::sqrt(double(d2[i])) - std::sqrt(r.dist2);
    CHECK(over <= slack);
    worst = std::fmax(worst, over / slack);
  }
  return worst;
}

}  // namespace

TEST_CASE_TEMPLATE("closest lanes: the leaf filter stays within the slack at every scale", T, Width<4>, Width<8>) {
  constexpr int W = T::value;
  mq::test::Rng rng(11);
  double worst = -1e300;
  for (float scale : {1e-30f, 1e-20f, 1e-12f, 1e-6f, 1e-2f, 1.0f, 1e3f, 1e6f, 1e9f, 1e12f, 1e15f, 1e18f}) {
    for (float offset : {0.0f, 1e3f}) {
      CAPTURE(scale);
      CAPTURE(offset);
      for (int trial = 0; trial < 400; ++trial) {
        TriangleBlock<W> blk{};
        mq::Triangle tri[W];
        const mq::Vec3 o{offset * scale, -0.5f * offset * scale, 0.25f * offset * scale};
        for (int i = 0; i < W; ++i) {
          const mq::Triangle t = mq::test::hard_triangle(rng, o, scale, 6);
          tri[i] = t;
          set_lane(blk, i, t, std::uint32_t(i));
        }
        mq::Vec3 p;
        const int where = int(rng.below(4));
        const mq::Triangle& t0 = tri[rng.below(W)];
        const mq::Vec3 on = t0.v0 + (t0.v1 - t0.v0) * 0.3f + (t0.v2 - t0.v0) * 0.3f;
        if (where == 0) p = on;
        if (where == 1) p = on + rng.direction() * (1e-3f * scale);
        if (where == 2) p = o + rng.direction() * (rng.uniform(1, 100) * scale);
        if (where == 3) p = t0.v1 + rng.direction() * (rng.uniform(0, 1) * scale);
        worst = std::fmax(worst, check_block<W>(blk, tri, p));
      }
    }
  }
  MESSAGE("every scale: largest leaf-filter overestimate " << worst << " of the slack");
}

TEST_CASE_TEMPLATE("closest lanes: thin and well-shaped triangles near the fast form's threshold, every corner order", T,
                   Width<4>, Width<8>) {
  // The region method's error grows as the smallest angle shrinks; lanes below the threshold (sin^2 < 1/64) give 0.
  // Points near region borders (corners, edges, just off the plane) are where a wrong region costs the most.
  constexpr int W = T::value;
  mq::test::Rng rng(23);
  double worst = -1e300;
  for (int trial = 0; trial < 40000; ++trial) {
    TriangleBlock<W> blk{};
    mq::Triangle tri[W];
    for (int i = 0; i < W; ++i) {
      auto corner = [&] { return mq::Vec3{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)}; };
      const mq::Vec3 a = corner(), b = corner();
      // Apex height relative to |ab| from 1e-7 (slivers) to 1 (well shaped), anywhere along ab or beyond it.
      const float h = std::pow(10.0f, rng.uniform(-7, 0)) * mq::length(b - a);
      const mq::Vec3 c = a + (b - a) * rng.uniform(-0.5f, 1.5f) + rng.direction() * h;
      const int r = int(rng.below(3));
      tri[i] = r == 0 ? mq::Triangle{a, b, c} : r == 1 ? mq::Triangle{b, c, a} : mq::Triangle{c, a, b};
      set_lane(blk, i, tri[i], std::uint32_t(i));
    }
    const mq::Triangle& t0 = tri[rng.below(W)];
    const float s = rng.uniform(0, 1), t = rng.uniform(0, 1 - s);
    const mq::Vec3 on = t0.v0 + (t0.v1 - t0.v0) * s + (t0.v2 - t0.v0) * t;
    const mq::Vec3 p = on + rng.direction() * std::pow(10.0f, rng.uniform(-7, 0));
    worst = std::fmax(worst, check_block<W>(blk, tri, p));
  }
  MESSAGE("thin and well-shaped: largest leaf-filter overestimate " << worst << " of the slack");
}

TEST_CASE_TEMPLATE("closest lanes: bvh equals naive on meshes of slivers, degenerate and well-shaped triangles", T,
                   Width<4>, Width<8>) {
  mq::test::Rng rng(31);
  std::vector<mq::Vec3> corners;
  for (int i = 0; i < 3000; ++i) {
    const mq::Vec3 a{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)};
    const mq::Vec3 b = a + rng.direction() * rng.uniform(0.01f, 0.1f);
    const int kind = int(rng.below(4));
    mq::Vec3 c = a + (b - a) * rng.uniform(0, 1) + rng.direction() * (0.05f * std::pow(10.0f, rng.uniform(-6, 0)));
    if (kind == 1) c = a;                      // degenerate: a = c
    if (kind == 2) c = a + (b - a) * 3.0f;     // collinear
    corners.insert(corners.end(), {a, b, c});
  }
  const mq::Mesh m = mq::Mesh::from_soup(corners);
  const mq::Scene bvh = mq::Scene::build(m, {.structure = mq::Structure::bvh, .width = T::value});
  const mq::Scene naive = mq::Scene::build(m, {.structure = mq::Structure::naive});
  std::vector<mq::Vec3> pts;
  for (int i = 0; i < 1500; ++i) pts.push_back({rng.uniform(-1.2f, 1.2f), rng.uniform(-1.2f, 1.2f), rng.uniform(-1.2f, 1.2f)});
  for (int i = 0; i < 1500; ++i) {  // on and just off the triangles
    const std::size_t k = rng.below(std::uint32_t(corners.size() / 3));
    const mq::Vec3 q = corners[3 * k] + (corners[3 * k + 1] - corners[3 * k]) * rng.uniform(0, 0.5f) +
                       (corners[3 * k + 2] - corners[3 * k]) * rng.uniform(0, 0.5f);
    pts.push_back(i % 2 == 0 ? q : q + rng.direction() * std::pow(10.0f, rng.uniform(-7, -2)));
  }
  std::vector<mq::ClosestPoint> batch(pts.size());
  bvh.closest_points(pts, batch);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    CAPTURE(i);
    const mq::ClosestPoint a = bvh.closest_point(pts[i]), b = naive.closest_point(pts[i]);
    REQUIRE(a.prim == b.prim);
    CHECK(a.distance == b.distance);
    CHECK(a.u == b.u);
    CHECK(a.v == b.v);
    CHECK(batch[i].prim == b.prim);
    CHECK(batch[i].distance == b.distance);
  }
}
