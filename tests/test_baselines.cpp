// The naive and bbox structures: against each other (bit for bit), against float64 brute force, and on bad input.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "meshquery/meshquery.hpp"
#include "support/reference64.hpp"
#include "support/scenes.hpp"

using namespace mq;

namespace {

bool same_hit(const Hit& a, const Hit& b) { return a.prim == b.prim && a.t == b.t && a.u == b.u && a.v == b.v; }

bool same_point(const ClosestPoint& a, const ClosestPoint& b) {
  return a.prim == b.prim && a.point == b.point && a.distance == b.distance && a.u == b.u && a.v == b.v;
}

// Float64 closest distance from p to triangle t, valid for degenerate triangles too (then: nearest edge).
double ref_distance(Vec3 p, const Triangle& t) {
  const ref::D3 P = ref::d3(p), A = ref::d3(t.v0), B = ref::d3(t.v1), C = ref::d3(t.v2);
  double d = std::min({ref::dist(P, ref::closest_on_segment(P, A, B)), ref::dist(P, ref::closest_on_segment(P, A, C)),
                       ref::dist(P, ref::closest_on_segment(P, B, C))});
  const ref::D3 n = ref::cross(B - A, C - A);
  if (ref::norm(n) > 1e-9 * ref::norm(B - A) * ref::norm(C - A)) {
    double u, v;
    d = std::min(d, ref::dist(P, ref::closest_on_triangle(P, A, B, C, u, v)));
  }
  return d;
}

std::vector<Ray> test_rays(const Mesh& m, std::uint64_t seed) {
  const Aabb box = m.empty() ? Aabb{{0, 0, 0}, {1, 1, 1}} : test::bounds(m);
  std::vector<Ray> rays = test::random_rays(seed, 200, box);
  const std::vector<Ray> cam = test::camera_rays(box, 12, 12);
  rays.insert(rays.end(), cam.begin(), cam.end());
  return rays;
}

}  // namespace

TEST_CASE("baselines: naive and bbox give identical answers on the standard meshes, batch = single") {
  for (const test::NamedMesh& nm : test::standard_meshes()) {
    CAPTURE(nm.name);
    const Scene naive = Scene::build(nm.mesh, {.structure = Structure::naive});
    const Scene bbox = Scene::build(nm.mesh, {.structure = Structure::bbox});
    CHECK(naive.structure() == Structure::naive);
    CHECK(bbox.structure() == Structure::bbox);
    CHECK(naive.stats().triangles == nm.mesh.triangle_count());
    const std::vector<Ray> rays = test_rays(nm.mesh, 17);
    std::vector<Hit> batch(rays.size());
    std::vector<std::uint8_t> occ(rays.size());
    bbox.intersect(rays, batch, {.threads = 2});
    bbox.occluded(rays, occ, {.threads = 2});
    for (std::size_t i = 0; i < rays.size(); ++i) {
      const Hit h = naive.intersect(rays[i]);
      CHECK_MESSAGE(same_hit(h, bbox.intersect(rays[i])), "ray " << i);
      CHECK_MESSAGE(same_hit(h, batch[i]), "ray " << i);
      CHECK(naive.occluded(rays[i]) == h.is_hit());
      CHECK(bool(occ[i]) == h.is_hit());
      if (h.is_hit()) CHECK(nm.mesh.is_finite_triangle(h.prim));
    }
    const Aabb box = nm.mesh.empty() ? Aabb{{0, 0, 0}, {1, 1, 1}} : test::bounds(nm.mesh);
    const std::vector<Vec3> points = test::random_points(23, 50, box);
    std::vector<ClosestPoint> cps(points.size());
    bbox.closest_points(points, cps, inf, {.threads = 2});
    for (std::size_t i = 0; i < points.size(); ++i) {
      const ClosestPoint c = naive.closest_point(points[i]);
      CHECK(same_point(c, bbox.closest_point(points[i])));
      CHECK(same_point(c, cps[i]));
      CHECK(c.is_found() == !naive.mesh().empty());
      if (!c.is_found()) continue;
      CHECK(nm.mesh.is_finite_triangle(c.prim));
      // Range limits are inclusive and consistent with triangles_within.
      CHECK(naive.closest_point(points[i], c.distance).prim == c.prim);
      CHECK(bbox.closest_point(points[i], c.distance).prim == c.prim);
      if (c.distance > 0.0f) {
        CHECK_FALSE(naive.closest_point(points[i], std::nextafter(c.distance, 0.0f)).is_found());
        CHECK_FALSE(bbox.closest_point(points[i], std::nextafter(c.distance, 0.0f)).is_found());
      }
      const std::vector<std::uint32_t> within = naive.triangles_within(points[i], c.distance * 1.5f);
      CHECK(within == bbox.triangles_within(points[i], c.distance * 1.5f));
      CHECK(std::binary_search(within.begin(), within.end(), c.prim));
    }
  }
}

TEST_CASE("baselines: naive agrees with float64 brute force, ray by ray and point by point") {
  for (const char* name : {"soup 3", "soup big triangles", "soup scale 1e3", "soup offset 1e5", "sphere",
                           "slivers", "soup with nan/inf vertices", "soup with a 1e30 vertex"}) {
    const std::string mesh_name = name;
    CAPTURE(mesh_name);
    test::NamedMesh nm;
    for (test::NamedMesh& m : test::standard_meshes())
      if (m.name == name) nm = m;
    REQUIRE(!nm.mesh.empty());
    const Mesh& mesh = nm.mesh;
    const Scene naive = Scene::build(mesh, {.structure = Structure::naive});
    int near_ties = 0;
    for (const Ray& r : test_rays(mesh, 29)) {
      // Reference: nearest Moller-Trumbore hit in double over all finite triangles.
      double best_t = std::numeric_limits<double>::infinity();
      for (std::size_t p = 0; p < mesh.triangle_count(); ++p) {
        if (!mesh.is_finite_triangle(p)) continue;
        const Triangle t = mesh.triangle(p);
        double tt, u, v;
        if (ref::ray_triangle(ref::d3(r.origin), ref::d3(r.direction), ref::d3(t.v0), ref::d3(t.v1), ref::d3(t.v2),
                              tt, u, v) && tt >= r.tmin && tt <= r.tmax && std::min({u, v, 1 - u - v}) > 1e-4)
          best_t = std::min(best_t, tt);
      }
      const Hit h = naive.intersect(r);
      if (best_t == std::numeric_limits<double>::infinity()) continue;  // reference misses or grazes an edge
      REQUIRE(h.is_hit());
      const double scale = std::max(1.0, std::fabs(best_t)) * ref::norm(ref::d3(r.direction));
      if (std::fabs(h.t - best_t) * ref::norm(ref::d3(r.direction)) > 1e-4 * scale) ++near_ties;  // hit closer
      CHECK(h.t <= best_t + 1e-5 * scale);
    }
    CHECK(near_ties < 5);
    for (const Vec3& p : test::random_points(31, 100, test::bounds(mesh))) {
      double best = std::numeric_limits<double>::infinity();
      for (std::size_t t = 0; t < mesh.triangle_count(); ++t)
        if (mesh.is_finite_triangle(t)) best = std::min(best, ref_distance(p, mesh.triangle(t)));
      const ClosestPoint c = naive.closest_point(p);
      REQUIRE(c.is_found());
      // Distances to 1e-6 relative; the point is rounded to float once, so it is within ulp(|point|) of the
      // triangle and of the reported distance.
      const double ulp = 1.2e-7 * std::max({std::fabs(c.point.x), std::fabs(c.point.y), std::fabs(c.point.z)});
      CHECK(std::fabs(c.distance - best) <= 1e-6 * best + 1e-300);
      const Triangle t = mesh.triangle(c.prim);
      CHECK(ref_distance(c.point, t) <= 2 * ulp + 1e-300);
      CHECK(std::fabs(ref::dist(ref::d3(p), ref::d3(c.point)) - c.distance) <= 1e-6 * best + 2 * ulp);
    }
  }
}

TEST_CASE("baselines: empty meshes, all-NaN meshes and bad queries find nothing") {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<Vec3> bad = {{nan, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, inf}, {1, 0, 0}, {0, 1, 0}};
  for (Structure s : {Structure::naive, Structure::bbox}) {
    for (const Mesh& m : {Mesh{}, Mesh::from_soup(bad)}) {
      const Scene scene = Scene::build(m, {.structure = s});
      CHECK(scene.stats().referenced_triangles == 0);
      CHECK_FALSE(scene.intersect({{0.1f, 0.1f, 1}, {0, 0, -1}}).is_hit());
      CHECK_FALSE(scene.occluded({{0.1f, 0.1f, 1}, {0, 0, -1}}));
      CHECK_FALSE(scene.closest_point({0, 0, 0}).is_found());
      CHECK(scene.triangles_within({0, 0, 0}, inf).empty());
    }
    const Scene one = Scene::build(Mesh::from_soup(std::vector<Vec3>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}),
                                   {.structure = s});
    CHECK(one.closest_point({0.25f, 0.25f, 2}).distance == 2.0f);
    CHECK(one.closest_point({0.25f, 0.25f, 2}, 2.0f).is_found());
    CHECK_FALSE(one.closest_point({0.25f, 0.25f, 2}, 1.999f).is_found());
    CHECK_FALSE(one.closest_point({nan, 0, 0}).is_found());
    CHECK_FALSE(one.closest_point({0, 0, 0}, -1.0f).is_found());
    CHECK_FALSE(one.closest_point({0, 0, 0}, nan).is_found());
    CHECK(one.triangles_within({nan, 0, 0}, 10.0f).empty());
    CHECK(one.triangles_within({0, 0, 0}, -1.0f).empty());
    CHECK(one.triangles_within({0.25f, 0.25f, 2}, 2.0f) == std::vector<std::uint32_t>{0});
    // A hit exactly at tmax counts; the bbox rejection stays conservative there.
    const Hit h = one.intersect({{0.25f, 0.25f, 2}, {0, 0, -1}, 0.0f, 2.0f});
    CHECK(h.is_hit());
    CHECK(h.t == 2.0f);
    CHECK(h.u == 0.25f);
    CHECK(h.v == 0.25f);
    CHECK_FALSE(one.intersect({{0.25f, 0.25f, 2}, {0, 0, -1}, 0.0f, std::nextafter(2.0f, 0.0f)}).is_hit());
    // Rays starting on the triangle (t = 0), both directions.
    CHECK(one.intersect({{0.25f, 0.25f, 0}, {0, 0, 1}}).t == 0.0f);
    CHECK(one.intersect({{0.25f, 0.25f, 0}, {0.5f, 0.25f, -1}}).t == 0.0f);
  }
}

TEST_CASE("baselines: closest hit picks the nearest, ties go to the lowest prim id") {
  // Two copies of one triangle (equal t), and a farther one listed first.
  const std::vector<Vec3> soup = {{0, 0, -1}, {1, 0, -1}, {0, 1, -1}, {0, 0, 0}, {1, 0, 0}, {0, 1, 0},
                                  {0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  for (Structure s : {Structure::naive, Structure::bbox}) {
    const Scene scene = Scene::build(Mesh::from_soup(soup), {.structure = s});
    const Hit h = scene.intersect({{0.2f, 0.2f, 1}, {0, 0, -1}});
    CHECK(h.prim == 1);
    CHECK(h.t == 1.0f);
    CHECK(scene.closest_point({0.2f, 0.2f, 1}).prim == 1);
    CHECK(scene.triangles_within({0.2f, 0.2f, 1}, 1.0f) == std::vector<std::uint32_t>{1, 2});
  }
}

TEST_CASE("baselines: the bbox rejection is conservative at the box boundary (cube faces, far origins)") {
  // A closed unit cube (12 triangles) whose faces ARE the bounding box; rays from far away aimed exactly at its
  // corners and edge points, with tmin/tmax set exactly at the naive hit.
  const std::vector<Vec3> corners = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  const std::vector<std::uint32_t> idx = {0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4,
                                          1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6, 3, 0, 4, 3, 4, 7};
  test::Rng rng(51);
  for (float scale : {1e-3f, 1.0f, 1e3f})
    for (Vec3 offset : {Vec3{}, Vec3{1e5f, -1e5f, 1e5f}}) {
      if (offset.x != 0 && scale < 1.0f) continue;  // a 1e-3 cube at 1e5 collapses to one float point
      std::vector<Vec3> pos;
      for (Vec3 c : corners) pos.push_back(offset + c * scale);
      const Mesh m = Mesh::from_indexed(pos, idx);
      const Scene naive = Scene::build(m, {.structure = Structure::naive});
      const Scene bbox = Scene::build(m, {.structure = Structure::bbox});
      int hits = 0;
      for (int i = 0; i < 3000; ++i) {
        const Vec3 a = pos[rng.below(8)], b = pos[rng.below(8)];
        const Vec3 target = i % 2 ? a : a + (b - a) * 0.5f;
        const Vec3 o = offset + rng.direction() * (scale * rng.uniform(1.5f, 100.0f)) + Vec3{0.5f, 0.5f, 0.5f} * scale;
        Ray r{o, target - o};
        const Hit h = naive.intersect(r);
        CHECK(same_hit(h, bbox.intersect(r)));
        if (!h.is_hit()) continue;
        ++hits;
        r.tmin = r.tmax = h.t;  // exactly at the hit
        CHECK(same_hit(naive.intersect(r), bbox.intersect(r)));
        CHECK(bbox.occluded(r));
      }
      CHECK(hits > 2000);
    }
}
