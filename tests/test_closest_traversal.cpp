// The building blocks of the closest-point traversal: the branch-free near-to-far child order, the slot stack it
// writes into (including its move from inline storage to the heap, which real trees rarely reach), and the SIMD
// point-triangle filter's error bound at every scale.
#include <doctest/doctest.h>

#include <algorithm>
#include <bit>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <utility>
#include <vector>

#include "bvh/triangle_block.hpp"
#include "math/closest_triangle.hpp"
#include "query/closest_stack.hpp"
#include "simd/point_box_order.hpp"
#include "simd/point_triangle_distance.hpp"
#include "support/hard_triangles.hpp"
#include "support/scenes.hpp"
#include "support/width.hpp"

namespace {

using namespace mq::detail;
using mq::test::Width;
using mq::test::max_abs;
using mq::test::set_lane;

}  // namespace

TEST_CASE_TEMPLATE("closest traversal: near_far_slots orders hit lanes far to near, nearest_lane agrees", T, Width<4>,
                   Width<8>) {
  constexpr int W = T::value;
  mq::test::Rng rng(42);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float pool[] = {0.0f, -0.0f, 1.0f, 1.0f, 2.5f, 1e-30f, 3e38f, mq::inf, nan, 7.0f, FLT_MAX};
  for (int trial = 0; trial < 4000; ++trial) {
    alignas(64) float d[W];
    for (float& x : d) x = trial % 2 ? pool[rng.below(11)] : float(rng.below(1000)) * 0.25f;
    std::uint32_t bits = std::uint32_t(rng.below(1u << W));
    if (bits == 0) bits = 1;
    const int n = simd::popcount(bits);
    alignas(64) std::int32_t slot[W];
    near_far_slots<W>(simd::load<W>(d), simd::mask_from_bits<W>(bits), n, slot);
    // Every hit lane gets a distinct slot in 0..n-1, the others the scratch slot W.
    std::vector<int> owner(W + 1, -1);
    for (int i = 0; i < W; ++i) {
      CAPTURE(i);
      if (!((bits >> i) & 1u)) {
        CHECK(slot[i] == W);
        continue;
      }
      REQUIRE(slot[i] >= 0);
      REQUIRE(slot[i] < n);
      CHECK(owner[slot[i]] == -1);
      owner[slot[i]] = i;
    }
    // Slot n-1 (popped first) is the nearest; non-NaN distances never increase from slot n-1 down to 0 (the keys
    // are capped just below FLT_MAX, so FLT_MAX and +inf order as equals, by lane).
    const float cap = std::bit_cast<float>(0x7F7FFFF0u);
    for (int s = n - 1; s > 0; --s) {
      const float near = d[owner[s]], far = d[owner[s - 1]];
      if (!std::isnan(near) && !std::isnan(far)) CHECK(std::min(std::fabs(near), cap) <= std::min(std::fabs(far), cap));
    }
    // The traversal descends into nearest_lane and never pushes slot n-1: they must be the same lane.
    CHECK(nearest_lane<W>(simd::load<W>(d), simd::mask_from_bits<W>(bits)) == owner[n - 1]);
  }
}

TEST_CASE("closest traversal: SlotStack keeps its entries when it moves to the heap") {
  SlotStack<int, 8, 5> stack;
  int next = 0;
  std::vector<int> want;
  for (int round = 0; round < 100; ++round) {
    int* top = stack.slots();
    const int keep = round % 5;
    for (int k = 0; k < 5; ++k) top[k] = next + k;  // all Room slots may be written
    for (int k = 0; k < keep; ++k) want.push_back(next + k);
    stack.advance(std::size_t(keep));
    next += 5;
    if (round % 7 == 6) {
      CHECK(stack.pop() == want.back());
      want.pop_back();
    }
  }
  while (!want.empty()) {
    REQUIRE_FALSE(stack.empty());
    CHECK(stack.pop() == want.back());
    want.pop_back();
  }
  CHECK(stack.empty());
}

TEST_CASE_TEMPLATE("closest traversal: ScanFrontier pops the nearest entry within the bound, also past its inline room",
                   T, Width<4>, Width<8>) {
  constexpr int W = T::value;
  mq::test::Rng rng(5);
  ScanFrontier<W, 2 * W> front;  // small inline room: the move to heap memory happens several times
  std::vector<std::pair<float, std::uint32_t>> want;  // the reference: every entry held
  std::uint32_t ref = 0;
  for (int round = 0; round < 3000; ++round) {
    const int pushes = int(rng.below(4));
    for (int k = 0; k < pushes; ++k) {
      const float d2 = float(rng.below(64)) * 0.5f;  // ties are common
      const std::uint32_t r = std::uint32_t(round * 4 + k);
      front.push(d2, r);
      want.emplace_back(d2, r);
    }
    const float bound2 = float(rng.below(40));
    float nearest = mq::inf;
    for (const auto& e : want) nearest = std::min(nearest, e.first);
    const bool got = front.pop_within(bound2, ref);
    CHECK(got == (!want.empty() && nearest <= bound2));
    if (!got) continue;
    const auto it = std::find_if(want.begin(), want.end(), [&](const auto& e) { return e.second == ref; });
    REQUIRE(it != want.end());
    CHECK(it->first == nearest);
    want.erase(it);
  }
  for (;;) {  // drain: every remaining entry comes out, nearest first
    float nearest = mq::inf;
    for (const auto& e : want) nearest = std::min(nearest, e.first);
    if (!front.pop_within(mq::inf, ref)) break;
    const auto it = std::find_if(want.begin(), want.end(), [&](const auto& e) { return e.second == ref; });
    REQUIRE(it != want.end());
    CHECK(it->first == nearest);
    want.erase(it);
  }
  CHECK(want.empty());
}

namespace {

}  // namespace

TEST_CASE_TEMPLATE("closest traversal: the SIMD triangle distance stays within the slack at every scale", T, Width<4>,
                   Width<8>) {
  // The traversal culls with the SIMD distance plus a slack of 1024 ulp of the coordinate magnitude; the answer is
  // exact only if the SIMD distance never exceeds the double reference by more than that. Checked on ordinary,
  // sliver and degenerate triangles, points on, near and far, from 1e-30 to 1e18 (the plane terms once overflowed
  // float for triangles beyond ~1e6 across and the kernel then overestimated by the triangle's size).
  constexpr int W = T::value;
  mq::test::Rng rng(7);
  int checked = 0;
  for (float scale : {1e-30f, 1e-20f, 1e-12f, 1e-6f, 1e-2f, 1.0f, 1e3f, 1e6f, 1e9f, 1e12f, 1e15f, 1e18f}) {
    for (float offset : {0.0f, 1e3f}) {
      CAPTURE(scale);
      CAPTURE(offset);
      for (int trial = 0; trial < 300; ++trial) {
        TriangleBlock<W> blk{};
        mq::Triangle tri[W];
        const mq::Vec3 o{offset * scale, -0.5f * offset * scale, 0.25f * offset * scale};
        for (int i = 0; i < W; ++i) {
          const mq::Triangle t = mq::test::hard_triangle(rng, o, scale, 4);
          tri[i] = t;
          set_lane(blk, i, t, std::uint32_t(i));
        }
        mq::Vec3 p;
        const int where = int(rng.below(3));
        const mq::Triangle& t0 = tri[rng.below(W)];
        const mq::Vec3 on = t0.v0 + (t0.v1 - t0.v0) * 0.3f + (t0.v2 - t0.v0) * 0.3f;
        if (where == 0) p = on;
        if (where == 1) p = on + rng.direction() * (1e-3f * scale);
        if (where == 2) p = o + rng.direction() * (rng.uniform(1, 100) * scale);
        alignas(64) float d2[W];
        simd::store<W>(d2, point_triangle_distance2<W>(blk, p));
        for (int i = 0; i < W; ++i) {
          CAPTURE(i);
          const TrianglePointD r = closest_point_on_triangle_d(DVec3(p), DVec3(tri[i].v0), DVec3(tri[i].v1), DVec3(tri[i].v2));
          const float m = std::fmax(max_abs(p), std::fmax(max_abs(tri[i].v0), std::fmax(max_abs(tri[i].v1), max_abs(tri[i].v2))));
          const double slack = 1024.0 * FLT_EPSILON * m + 0x1p-60;  // closest_slack
          REQUIRE_FALSE(std::isnan(d2[i]));
          if (std::isinf(d2[i])) {
            CHECK(r.dist2 > 0.99 * FLT_MAX);  // only squared distances beyond float's range
          } else {
            CHECK(std::sqrt(double(d2[i])) <= std::sqrt(r.dist2) + slack);
          }
          ++checked;
        }
      }
    }
  }
  CHECK(checked == 12 * 2 * 300 * W);
}

TEST_CASE_TEMPLATE("closest traversal: bvh equals naive on huge and tiny meshes", T, Width<4>, Width<8>) {
  auto check_mesh = [](const mq::Mesh& m, const std::vector<mq::Vec3>& pts) {
    const mq::Scene bvh = mq::Scene::build(m, {.structure = mq::Structure::bvh, .width = T::value});
    const mq::Scene naive = mq::Scene::build(m, {.structure = mq::Structure::naive});
    for (mq::Vec3 p : pts) {
      CAPTURE(p.x);
      const mq::ClosestPoint a = bvh.closest_point(p), b = naive.closest_point(p);
      CHECK(a.prim == b.prim);
      CHECK(a.distance == b.distance);
    }
  };
  for (float scale : {1e-25f, 1e-12f, 1e8f, 1e12f, 1e17f}) {
    CAPTURE(scale);
    const mq::Mesh m = mq::test::random_soup(31, 400, scale, {scale, -2 * scale, 0.5f * scale}, 0.2f);
    check_mesh(m, mq::test::random_points(32, 300, mq::test::bounds(m), 0.5f));
  }
  // Nearly flat triangles from 1 to 8e12 across along x, points just above them: the case that showed the overflow
  // (the kernel then returned an edge distance ~1e10 for a point 0.5 above a triangle, and the BVH culled it).
  std::vector<mq::Vec3> corners;
  for (int k = 0; k < 1500; ++k) {
    const float x = std::pow(1.02f, float(k)), s = 0.1f * x;
    for (mq::Vec3 c : {mq::Vec3{x, 0, 0}, mq::Vec3{x + s, 0, 0}, mq::Vec3{x, s, float(k % 3)}}) corners.push_back(c);
  }
  mq::test::Rng rng(5);
  std::vector<mq::Vec3> pts;
  for (int i = 0; i < 400; ++i) {
    const float x = std::pow(1.02f, rng.uniform(0, 1500));
    pts.push_back({x * rng.uniform(0.9f, 1.2f), x * rng.uniform(-0.1f, 0.2f), rng.uniform(-1, 3)});
  }
  check_mesh(mq::Mesh::from_soup(corners), pts);
}

TEST_CASE("closest reference: a point in a corner's vertex region gets that corner, exactly") {
  // The reference decides vertex regions first (the ties around a closest vertex, most of a query's reference
  // calls): the answer must be the corner itself with its exact barycentrics, for proper and degenerate triangles,
  // and no point of the triangle may be closer.
  mq::test::Rng rng(11);
  int in_region = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    auto corner = [&] { return mq::Vec3{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)}; };
    mq::Vec3 v[3] = {corner(), corner(), corner()};
    const int kind = int(rng.below(4));
    if (kind == 1) v[1] = v[0];                         // a = b
    if (kind == 2) v[2] = v[0] + (v[1] - v[0]) * 2.0f;  // collinear
    if (kind == 3) v[1] = v[2] = v[0];                  // a point
    const int k = int(rng.below(3));
    const mq::Vec3 p = v[k] + rng.direction() * rng.uniform(1e-3f, 2.0f);
    const DVec3 P(p), V(v[k]);
    // Strictly inside the region of corner k (a corner coincident with it does not count against it).
    bool region = true;
    for (int j = 0; j < 3; ++j)
      if (j != k && !(v[j] == v[k]) && !(dot(P - V, DVec3(v[j]) - V) < 0.0)) region = false;
    if (!region) continue;
    ++in_region;
    const TrianglePointD r = closest_point_on_triangle_d(P, DVec3(v[0]), DVec3(v[1]), DVec3(v[2]));
    CAPTURE(trial);
    // A coincident earlier corner is the same point; its barycentrics are its own.
    CHECK(r.point.x == V.x);
    CHECK(r.point.y == V.y);
    CHECK(r.point.z == V.z);
    const DVec3 rebuilt = DVec3(v[0]) * (1.0 - r.u - r.v) + DVec3(v[1]) * r.u + DVec3(v[2]) * r.v;
    CHECK(rebuilt.x == V.x);
    CHECK(rebuilt.y == V.y);
    CHECK(rebuilt.z == V.z);
    CHECK((r.u == 0.0 || r.u == 1.0));
    CHECK((r.v == 0.0 || r.v == 1.0));
    CHECK(r.dist2 == dot(P - V, P - V));
    for (int s = 0; s <= 8; ++s)
      for (int t = 0; s + t <= 8; ++t) {
        const DVec3 q = DVec3(v[0]) * ((8 - s - t) / 8.0) + DVec3(v[1]) * (s / 8.0) + DVec3(v[2]) * (t / 8.0);
        CHECK(dot(P - q, P - q) >= r.dist2 * (1.0 - 1e-12));
      }
  }
  CHECK(in_region > 3000);
}

TEST_CASE_TEMPLATE("closest traversal: thin triangles seen from near their plane are not culled", T, Width<4>,
                   Width<8>) {
  // n = ab x ac of a sliver carries a large relative error in float, which flipped the SIMD inside test and the
  // plane distance: the kernel said 2.37e-4 for a sliver 2.38e-5 away (1800 ulp of the coordinates, above the
  // slack), so a second triangle 5e-5 away won and the BVH disagreed with the naive scene. Bounded now for thin
  // triangles by the inradius bound (point_triangle_distance.hpp).
  const mq::Vec3 p{0x1.d5a06ap-3f, -0x1.59b514p-2f, 0x1.25307ap-1f};
  const mq::Triangle sliver{{-0x1.e610c4p-1f, 0x1.f8ff74p-1f, -0x1.c4473cp-2f},
                            {0x1.26ee18p-2f, -0x1.9cfacp-2f, 0x1.3ee47p-1f},
                            {0x1.d59b3cp-3f, -0x1.5a0fcp-2f, 0x1.257b46p-1f}};
  const mq::Vec3 q = p + mq::Vec3{0, 0, 5e-5f};
  const mq::Triangle other{q + mq::Vec3{-1e-5f, -1e-5f, 0}, q + mq::Vec3{1e-5f, -1e-5f, 0}, q + mq::Vec3{0, 1e-5f, 0}};
  for (const bool sliver_first : {true, false}) {
    CAPTURE(sliver_first);
    const std::vector<mq::Vec3> corners =
        sliver_first ? std::vector<mq::Vec3>{sliver.v0, sliver.v1, sliver.v2, other.v0, other.v1, other.v2}
                     : std::vector<mq::Vec3>{other.v0, other.v1, other.v2, sliver.v0, sliver.v1, sliver.v2};
    const mq::Mesh m = mq::Mesh::from_soup(corners);
    const mq::Scene bvh = mq::Scene::build(m, {.structure = mq::Structure::bvh, .width = T::value});
    const mq::Scene naive = mq::Scene::build(m, {.structure = mq::Structure::naive});
    const mq::ClosestPoint a = bvh.closest_point(p), b = naive.closest_point(p);
    CHECK(b.prim == (sliver_first ? 0u : 1u));  // the sliver is the nearer one
    CHECK(a.prim == b.prim);
    CHECK(a.distance == b.distance);
  }
  // And the kernel itself, against the reference, over slivers of relative height 1e-6..1e-3 in every corner order.
  constexpr int W = T::value;
  mq::test::Rng rng(19);
  double worst = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    TriangleBlock<W> blk{};
    mq::Triangle tri[W];
    for (int i = 0; i < W; ++i) {
      auto corner = [&] { return mq::Vec3{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)}; };
      const mq::Vec3 a = corner(), b = corner();
      const float h = std::pow(10.0f, rng.uniform(-6, -3));
      const mq::Vec3 c = a + (b - a) * rng.uniform(0, 1) + rng.direction() * h;
      const int r = int(rng.below(3));
      tri[i] = r == 0 ? mq::Triangle{a, b, c} : r == 1 ? mq::Triangle{b, c, a} : mq::Triangle{c, a, b};
      set_lane(blk, i, tri[i], std::uint32_t(i));
    }
    const mq::Triangle& t0 = tri[rng.below(W)];
    const mq::Vec3 p0 = t0.v0 + (t0.v1 - t0.v0) * rng.uniform(0, 1) * 0.5f + (t0.v2 - t0.v0) * rng.uniform(0, 1) * 0.5f +
                        rng.direction() * std::pow(10.0f, rng.uniform(-5, -2));
    alignas(64) float d2[W];
    simd::store<W>(d2, point_triangle_distance2<W>(blk, p0));
    for (int i = 0; i < W; ++i) {
      const TrianglePointD r = closest_point_on_triangle_d(DVec3(p0), DVec3(tri[i].v0), DVec3(tri[i].v1), DVec3(tri[i].v2));
      const float m = std::fmax(max_abs(p0), std::fmax(max_abs(tri[i].v0), std::fmax(max_abs(tri[i].v1), max_abs(tri[i].v2))));
      const double over = (std::sqrt(double(d2[i])) - std::sqrt(r.dist2)) / (FLT_EPSILON * m);
      worst = std::fmax(worst, over);
      CHECK(over <= 1024.0);  // closest_slack
    }
  }
  MESSAGE("thin triangles: largest SIMD overestimate " << worst << " ulp of the coordinates (slack 1024)");
}
