// Closest point and triangles-within-radius on the wide BVH (W = 4, 8), checked point by point against the naive
// scene: the BVH decides every candidate with the same scalar reference and rule, so answers are identical
// (same prim, bitwise-equal point, distance, u, v), not merely close.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "meshquery/meshquery.hpp"
#include "support/scenes.hpp"
#include "support/width.hpp"

namespace {

using namespace mq;
using mq::test::Width;

Scene build_bvh(const Mesh& mesh, int width) {
  return Scene::build(mesh, BuildOptions{.structure = Structure::bvh, .width = width});
}
Scene build_naive(const Mesh& mesh) { return Scene::build(mesh, BuildOptions{.structure = Structure::naive}); }

/// Points on (corners, centroids, edge midpoints), just off, near and far from the surface, plus uniform ones.
std::vector<Vec3> query_points(const Mesh& mesh, std::uint64_t seed) {
  Aabb box = test::bounds(mesh);
  if (box.is_empty()) box = Aabb{{0, 0, 0}, {1, 1, 1}};
  std::vector<Vec3> pts = test::random_points(seed, 150, box);
  const Vec3 e = box.extent();
  const float size = std::fmax(e.x, std::fmax(e.y, e.z));
  test::Rng rng(seed + 17);
  const std::size_t n = mesh.triangle_count();
  for (int k = 0; k < 60 && n > 0; ++k) {
    const std::size_t prim = rng.below(n);
    if (!mesh.is_finite_triangle(prim)) continue;
    const Triangle t = mesh.triangle(prim);
    const Vec3 c = (t.v0 + t.v1 + t.v2) * (1.0f / 3.0f);
    pts.push_back(t.v0);
    pts.push_back(c);
    pts.push_back((t.v1 + t.v2) * 0.5f);
    const Vec3 nrm = cross(t.v1 - t.v0, t.v2 - t.v0);
    const float len = length(nrm);
    if (len > 0 && std::isfinite(len)) {
      pts.push_back(c + nrm * (1e-4f * size / len));
      pts.push_back(c - nrm * (1e-2f * size / len));
    }
  }
  const Vec3 mid = box.lo + e * 0.5f;
  for (int k = 0; k < 10; ++k) pts.push_back(mid + rng.direction() * (10.0f * size + 1.0f));
  return pts;
}

void check_same(const ClosestPoint& got, const ClosestPoint& want) {
  CHECK(got.prim == want.prim);
  CHECK(got.distance == want.distance);
  CHECK(got.point == want.point);
  CHECK(got.u == want.u);
  CHECK(got.v == want.v);
}

}  // namespace

TEST_CASE_TEMPLATE("closest_point: bvh equals naive point by point", T, Width<4>, Width<8>) {
  std::uint64_t seed = 1;
  for (const test::NamedMesh& nm : test::standard_meshes()) {
    CAPTURE(nm.name);
    const Scene naive = build_naive(nm.mesh);
    const Scene bvh = build_bvh(nm.mesh, T::value);
    const std::vector<Vec3> pts = query_points(nm.mesh, seed++);
    for (std::size_t i = 0; i < pts.size(); ++i) {
      CAPTURE(i);
      const ClosestPoint want = naive.closest_point(pts[i]);
      check_same(bvh.closest_point(pts[i]), want);
      // A range just at, just below and well below the answer.
      if (want.is_found()) {
        check_same(bvh.closest_point(pts[i], want.distance), naive.closest_point(pts[i], want.distance));
        const float below = std::nextafter(want.distance, 0.0f);
        check_same(bvh.closest_point(pts[i], below), naive.closest_point(pts[i], below));
        check_same(bvh.closest_point(pts[i], want.distance * 0.5f), naive.closest_point(pts[i], want.distance * 0.5f));
      }
      check_same(bvh.closest_point(pts[i], 0.0f), naive.closest_point(pts[i], 0.0f));
    }
  }
}

TEST_CASE_TEMPLATE("closest_point: triangles_within equals naive", T, Width<4>, Width<8>) {
  std::uint64_t seed = 100;
  for (const test::NamedMesh& nm : test::standard_meshes()) {
    CAPTURE(nm.name);
    const Scene naive = build_naive(nm.mesh);
    const Scene bvh = build_bvh(nm.mesh, T::value);
    Aabb box = test::bounds(nm.mesh);
    const Vec3 e = box.is_empty() ? Vec3{1, 1, 1} : box.extent();
    const float size = std::fmax(e.x, std::fmax(e.y, e.z));
    const std::vector<Vec3> pts = query_points(nm.mesh, seed++);
    for (std::size_t i = 0; i < pts.size(); i += 3) {
      CAPTURE(i);
      for (float r : {0.0f, 0.01f * size, 0.1f * size, naive.closest_point(pts[i]).distance}) {
        CAPTURE(r);
        CHECK(bvh.triangles_within(pts[i], r) == naive.triangles_within(pts[i], r));
      }
    }
  }
}

TEST_CASE_TEMPLATE("closest_point: degenerate triangles, ties and bad input", T, Width<4>, Width<8>) {
  // a = b != c: the textbook region method gives 0/0 here.
  {
    const Scene s = build_bvh(Mesh::from_soup(std::vector<Vec3>{{0, 0, 0}, {0, 0, 0}, {1, 0, 0}}), T::value);
    const ClosestPoint c = s.closest_point({0.5f, 1, 0});
    CHECK(c.prim == 0);
    CHECK(c.point == Vec3{0.5f, 0, 0});
    CHECK(c.distance == 1.0f);
  }
  // Collinear corners: the closest point lies on the longest edge.
  {
    const Scene s = build_bvh(Mesh::from_soup(std::vector<Vec3>{{0, 0, 0}, {3, 0, 0}, {1, 0, 0}}), T::value);
    const ClosestPoint c = s.closest_point({2.5f, 2, 0});
    CHECK(c.prim == 0);
    CHECK(c.point == Vec3{2.5f, 0, 0});
    CHECK(c.distance == 2.0f);
  }
  // Many identical triangles: the smallest prim id wins the tie.
  {
    const Scene s = build_bvh(test::duplicates(500), T::value);
    const std::vector<Vec3> pts = test::random_points(5, 50, test::bounds(s.mesh()), 2.0f);
    for (Vec3 p : pts) CHECK(s.closest_point(p).prim == 0);
  }
  // A vertex shared by many triangles (a closed sphere): ties at the vertex go to the smallest id, as in naive.
  {
    const Mesh m = test::sphere(12, 24, 1.0f);
    const Scene s = build_bvh(m, T::value), naive = build_naive(m);
    for (Vec3 p : m.positions()) {
      check_same(s.closest_point(p * 1.5f), naive.closest_point(p * 1.5f));
      check_same(s.closest_point(p), naive.closest_point(p));
    }
  }
  // Bad input: nothing found, never NaN.
  {
    const Scene s = build_bvh(test::random_soup(9, 100), T::value);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    CHECK_FALSE(s.closest_point({nan, 0, 0}).is_found());
    CHECK_FALSE(s.closest_point({inf, 0, 0}).is_found());
    CHECK_FALSE(s.closest_point({0, 0, 0}, -1.0f).is_found());
    CHECK_FALSE(s.closest_point({0, 0, 0}, nan).is_found());
    CHECK(s.closest_point({0, 0, 0}, -1.0f).distance == inf);
    CHECK(s.triangles_within({nan, 0, 0}, 1.0f).empty());
    CHECK(s.triangles_within({0, 0, 0}, -1.0f).empty());
    const ClosestPoint far = s.closest_point({1e20f, -1e20f, 1e20f});
    CHECK(far.is_found());
    CHECK(std::isfinite(far.distance));
    CHECK_FALSE(build_bvh(Mesh{}, T::value).closest_point({0, 0, 0}).is_found());
  }
}

TEST_CASE_TEMPLATE("closest_point: batch equals single queries", T, Width<4>, Width<8>) {
  const Mesh m = test::random_soup(77, 3000);
  const Scene s = build_bvh(m, T::value);
  // More than 4096 points: the Morton order is then built from parallel chunks and two sorted halves.
  std::vector<Vec3> pts = test::random_points(78, 5000, test::bounds(m));
  pts[5] = {std::numeric_limits<float>::quiet_NaN(), 0, 0};
  pts[2600] = {0, -std::numeric_limits<float>::infinity(), 0};
  pts[4999] = {0, 0, std::numeric_limits<float>::quiet_NaN()};
  for (int threads : {1, 2}) {
    std::vector<ClosestPoint> out(pts.size());
    s.closest_points(pts, out, 0.2f, QueryOptions{.threads = threads});
    for (std::size_t i = 0; i < pts.size(); ++i) check_same(out[i], s.closest_point(pts[i], 0.2f));
  }
}

// The batch query visits points in Morton order and seeds each query with the nearest of the recent winners: every
// answer must still be the naive one, point by point, whatever the order, seed, range or thread count.
TEST_CASE_TEMPLATE("closest_point: batch (Morton order, seeded) equals naive point by point", T, Width<4>, Width<8>) {
  std::uint64_t seed = 300;
  for (const test::NamedMesh& nm : test::standard_meshes()) {
    CAPTURE(nm.name);
    const Scene naive = build_naive(nm.mesh);
    const Scene bvh = build_bvh(nm.mesh, T::value);
    std::vector<Vec3> pts = query_points(nm.mesh, seed++);
    const std::size_t n = pts.size();
    for (std::size_t i = 0; i < n; i += 7) pts.push_back(pts[i]);  // repeated points: equal Morton codes
    pts.push_back({std::numeric_limits<float>::quiet_NaN(), 0, 0});
    pts.push_back({0, std::numeric_limits<float>::infinity(), 0});
    Aabb box = test::bounds(nm.mesh);
    const Vec3 e = box.is_empty() ? Vec3{1, 1, 1} : box.extent();
    const float size = std::fmax(e.x, std::fmax(e.y, e.z));
    for (float max_dist : {inf, 0.05f * size, 0.0f}) {
      CAPTURE(max_dist);
      std::vector<ClosestPoint> want(pts.size());
      for (std::size_t i = 0; i < pts.size(); ++i) want[i] = naive.closest_point(pts[i], max_dist);
      for (int threads : {1, 2}) {
        CAPTURE(threads);
        std::vector<ClosestPoint> out(pts.size());
        bvh.closest_points(pts, out, max_dist, QueryOptions{.threads = threads});
        for (std::size_t i = 0; i < pts.size(); ++i) {
          CAPTURE(i);
          check_same(out[i], want[i]);
        }
      }
    }
  }
}

TEST_CASE_TEMPLATE("closest_point: batch over flat, huge and clustered point sets equals naive", T, Width<4>, Width<8>) {
  const Mesh m = test::random_soup(91, 2000);
  const Scene s = build_bvh(m, T::value);
  const Scene naive = build_naive(m);
  std::vector<std::vector<Vec3>> sets;
  std::vector<Vec3> flat = test::random_points(92, 400, test::bounds(m));
  for (Vec3& p : flat) p.z = 0.5f;  // a flat bounding box: one Morton coordinate for all
  sets.push_back(flat);
  sets.push_back({{3e38f, -3e38f, 0}, {-3e38f, 3e38f, 1e30f}, {0.5f, 0.5f, 0.5f}, {1e-30f, 0, 0}});  // extent overflows float
  sets.push_back(std::vector<Vec3>(300, Vec3{0.25f, 0.5f, 0.75f}));                                  // one point, many times
  for (const auto& pts : sets) {
    std::vector<ClosestPoint> out(pts.size());
    s.closest_points(pts, out, inf, QueryOptions{.threads = 1});
    for (std::size_t i = 0; i < pts.size(); ++i) {
      CAPTURE(i);
      check_same(out[i], naive.closest_point(pts[i]));
    }
  }
}

TEST_CASE_TEMPLATE("closest_point: a deep tree equals naive", T, Width<4>, Width<8>) {
  // Small triangles at geometrically growing distances along x: SAH peels them off a few at a time, so the tree is
  // deep and the first descent from a point keeps many siblings on the traversal stack.
  std::vector<Vec3> corners;
  for (int k = 0; k < 1200; ++k) {
    const float x = std::pow(1.01f, float(k));
    const float s = 0.1f * x;
    for (Vec3 c : {Vec3{x, 0, 0}, Vec3{x + s, 0, 0}, Vec3{x, s, float(k % 3)}}) corners.push_back(c);
  }
  const Mesh m = Mesh::from_soup(corners);
  // Leaves of at most 8 triangles keep the tree deep whatever the default leaf size.
  const Scene s = Scene::build(m, BuildOptions{.structure = Structure::bvh, .width = T::value, .max_leaf_size = 8});
  const Scene naive = build_naive(m);
  CHECK(s.stats().depth >= 10);
  for (Vec3 p : test::random_points(11, 300, test::bounds(m), 1.2f)) check_same(s.closest_point(p), naive.closest_point(p));
  for (float x : {0.5f, 3.0f, 1e3f, 1e5f, 1e7f}) check_same(s.closest_point({x, 1.0f, 2.0f}), naive.closest_point({x, 1.0f, 2.0f}));
  // The batch too: its seeds (the nearest of the recent winners) may lie far down the x axis from the next point.
  std::vector<Vec3> pts = test::random_points(12, 300, test::bounds(m), 1.2f);
  for (float x : {0.5f, 3.0f, 1e3f, 1e5f, 1e7f}) pts.push_back({x, 1.0f, 2.0f});
  std::vector<ClosestPoint> out(pts.size());
  s.closest_points(pts, out, inf, QueryOptions{.threads = 1});
  for (std::size_t i = 0; i < pts.size(); ++i) {
    CAPTURE(i);
    check_same(out[i], naive.closest_point(pts[i]));
  }
}

TEST_CASE_TEMPLATE("closest_point: batch with many tied candidate blocks equals naive", T, Width<4>, Width<8>) {
  // 200 triangles fanned around one hub corner (a shallow cone): a point above the hub is equally near all of them,
  // so many leaf blocks hold candidates at once and are queued and decided several at a time by the seeded batch
  // (closest_point.cpp); ties go to the smallest prim id. Points near the hub, on the rim and far away too.
  std::vector<Vec3> corners;
  constexpr int kFan = 200;
  for (int k = 0; k < kFan; ++k) {
    const float a0 = 6.2831853f * float(k) / kFan, a1 = 6.2831853f * float(k + 1) / kFan;
    for (Vec3 c : {Vec3{0, 0, 0}, Vec3{std::cos(a0), std::sin(a0), -0.1f}, Vec3{std::cos(a1), std::sin(a1), -0.1f}})
      corners.push_back(c);
  }
  const Mesh m = Mesh::from_soup(corners);
  const Scene s = Scene::build(m, BuildOptions{.structure = Structure::bvh, .width = T::value, .max_leaf_size = 4});
  const Scene naive = build_naive(m);
  std::vector<Vec3> pts;
  for (float z : {1e-6f, 0.01f, 0.5f, 3.0f, 100.0f}) pts.push_back({0, 0, z});
  for (Vec3 p : test::random_points(21, 200, Aabb{{-0.05f, -0.05f, 0.0f}, {0.05f, 0.05f, 2.0f}}, 0.0f))
    pts.push_back(p);
  for (Vec3 p : test::random_points(22, 200, test::bounds(m), 1.5f)) pts.push_back(p);
  std::vector<ClosestPoint> out(pts.size());
  s.closest_points(pts, out, inf, QueryOptions{.threads = 1});
  for (std::size_t i = 0; i < pts.size(); ++i) {
    CAPTURE(i);
    check_same(out[i], naive.closest_point(pts[i]));
    check_same(s.closest_point(pts[i]), naive.closest_point(pts[i]));
  }
}
