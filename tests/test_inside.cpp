// contains / signed_distance (generalized winding number) on closed meshes, for every structure.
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

std::vector<BuildOptions> structures() {
  return {BuildOptions{.structure = Structure::naive}, BuildOptions{.structure = Structure::bbox},
          BuildOptions{.structure = Structure::bvh, .width = 4}, BuildOptions{.structure = Structure::bvh, .width = 8}};
}

/// Points at radius fractions `f` of a sphere around `center` in random directions.
std::vector<Vec3> shell_points(std::uint64_t seed, int n, Vec3 center, float radius, float f) {
  test::Rng rng(seed);
  std::vector<Vec3> out;
  for (int i = 0; i < n; ++i) out.push_back(center + rng.direction() * (radius * f));
  return out;
}

}  // namespace

TEST_CASE("inside: closed spheres at several scales and offsets, every structure") {
  struct Case {
    float radius;
    Vec3 center;
    float perturb;
  };
  for (const Case& c : {Case{1.0f, {0, 0, 0}, 0.0f}, Case{1e-3f, {0.5f, 0, 0}, 0.05f}, Case{1e3f, {0, 0, 0}, 0.05f},
                        Case{10.0f, {1e5f, 2e4f, -1e5f}, 0.05f}}) {
    CAPTURE(c.radius);
    const Mesh m = test::sphere(16, 32, c.radius, c.center, c.perturb, 3);
    for (const BuildOptions& o : structures()) {
      CAPTURE(to_string(o.structure));
      CAPTURE(o.width);
      const Scene s = Scene::build(m, o);
      for (float f : {0.0f, 0.3f, 0.8f}) {
        for (Vec3 p : shell_points(11, 20, c.center, c.radius, f)) {
          CHECK(s.contains(p));
          const float d = s.signed_distance(p);
          CHECK(d < 0.0f);
          CHECK(-d == s.closest_point(p).distance);
        }
      }
      for (float f : {1.2f, 3.0f, 100.0f}) {
        for (Vec3 p : shell_points(12, 20, c.center, c.radius, f)) {
          CHECK_FALSE(s.contains(p));
          const float d = s.signed_distance(p);
          CHECK(d > 0.0f);
          CHECK(d == s.closest_point(p).distance);
        }
      }
      CHECK(s.signed_distance(m.positions()[5]) == 0.0f);  // on the surface
    }
  }
}

TEST_CASE("inside: orientation, open meshes and bad input") {
  // The sphere with every triangle flipped is inside-out but still encloses the same points.
  const Mesh m = test::sphere(12, 24);
  std::vector<std::uint32_t> flipped(m.indices().begin(), m.indices().end());
  for (std::size_t i = 0; i < flipped.size(); i += 3) std::swap(flipped[i + 1], flipped[i + 2]);
  const Scene inv = Scene::build(Mesh::from_indexed(m.positions(), flipped));
  CHECK(inv.contains({0.1f, 0.2f, -0.1f}));
  CHECK_FALSE(inv.contains({2, 0, 0}));

  // Two disjoint spheres: inside either.
  {
    const Mesh a = test::sphere(12, 24, 1.0f, {0, 0, 0}), b = test::sphere(12, 24, 1.0f, {5, 0, 0});
    std::vector<Vec3> pos(a.positions().begin(), a.positions().end());
    std::vector<std::uint32_t> idx(a.indices().begin(), a.indices().end());
    for (std::uint32_t i : b.indices()) idx.push_back(i + static_cast<std::uint32_t>(a.vertex_count()));
    pos.insert(pos.end(), b.positions().begin(), b.positions().end());
    const Scene two = Scene::build(Mesh::from_indexed(pos, idx));
    CHECK(two.contains({0, 0, 0}));
    CHECK(two.contains({5, 0.3f, 0}));
    CHECK_FALSE(two.contains({2.5f, 0, 0}));
  }

  // An open flat grid encloses nothing (winding number well below 1/2 away from it), and nothing is NaN.
  const Scene g = Scene::build(test::grid(10, 10));
  for (Vec3 p : test::random_points(4, 50, test::bounds(g.mesh()), 1.0f)) {
    CHECK_FALSE(g.contains(p + Vec3{0, 0, 0.5f}));
    CHECK_FALSE(std::isnan(g.signed_distance(p)));
  }

  const float nan = std::numeric_limits<float>::quiet_NaN();
  const Scene s = Scene::build(m);
  CHECK_FALSE(s.contains({nan, 0, 0}));
  CHECK(s.signed_distance({nan, 0, 0}) == inf);
  CHECK_FALSE(Scene().contains({0, 0, 0}));
  CHECK(Scene().signed_distance({0, 0, 0}) == inf);
}

// ---- the hierarchical winding number of BVH scenes against the exact O(N) sum, point by point ----

#include <thread>

#include "bvh/bvh_scene.hpp"
#include "query/winding_number.hpp"
#include "query/winding_number_tree.hpp"

namespace {

/// The test meshes for the hierarchical sum: closed (several scales, offsets, both orientations, nested), a
/// soup-subdivided closed sphere, open meshes, and the standard set (degenerate and hostile ones included).
std::vector<test::NamedMesh> winding_meshes() {
  std::vector<test::NamedMesh> out;
  out.push_back({"sphere", test::sphere(16, 32)});
  out.push_back({"sphere perturbed 1e-3", test::sphere(16, 32, 1e-3f, {0.5f, 0, 0}, 0.05f, 3)});
  out.push_back({"sphere perturbed 1e3", test::sphere(24, 48, 1e3f, {0, 0, 0}, 0.05f, 4)});
  out.push_back({"sphere offset 1e5", test::sphere(16, 32, 10.0f, {1e5f, 2e4f, -1e5f}, 0.05f, 3)});
  out.push_back({"sphere subdivided soup", test::subdivide(test::sphere(10, 20, 2.0f, {1, 2, 3}, 0.1f, 5), 2)});
  {
    const Mesh m = test::sphere(12, 24, 1.0f, {0, 0, 0}, 0.1f, 6);
    std::vector<std::uint32_t> flipped(m.indices().begin(), m.indices().end());
    for (std::size_t i = 0; i < flipped.size(); i += 3) std::swap(flipped[i + 1], flipped[i + 2]);
    out.push_back({"sphere inward", Mesh::from_indexed(m.positions(), flipped)});
  }
  {
    // Nested spheres: w = 2 in the inner one, 1 between them.
    const Mesh a = test::sphere(12, 24, 1.0f), b = test::sphere(12, 24, 0.5f, {0.1f, 0, 0}, 0.1f, 7);
    std::vector<Vec3> pos(a.positions().begin(), a.positions().end());
    std::vector<std::uint32_t> idx(a.indices().begin(), a.indices().end());
    for (std::uint32_t i : b.indices()) idx.push_back(i + static_cast<std::uint32_t>(a.vertex_count()));
    pos.insert(pos.end(), b.positions().begin(), b.positions().end());
    out.push_back({"nested spheres", Mesh::from_indexed(pos, idx)});
  }
  out.push_back({"grid (open)", test::grid(24, 24)});
  out.push_back({"grid offset 1e5 (open)", test::grid(8, 8, 10.0f, {1e5f, -1e5f, 1e5f})});
  out.push_back({"soup 2000 (open)", test::random_soup(8, 2000, 1.0f, {}, 0.2f)});
  for (test::NamedMesh& m : test::standard_meshes()) out.push_back(std::move(m));
  return out;
}

/// Points inside and around the mesh, on and near its surface (corners, edge midpoints, centroids pushed off
/// along the normal by 1e-2 and 1e-5 of the extent), and far away (10x and 1e3x the extent).
std::vector<Vec3> winding_points(const Mesh& m, std::uint64_t seed) {
  const Aabb box = test::bounds(m);
  std::vector<Vec3> out = test::random_points(seed, 60, box, 0.25f);
  if (box.is_empty()) return out;
  const Vec3 c = (box.lo + box.hi) * 0.5f;
  const float ext = std::max(length(box.extent()), 1e-30f);
  test::Rng rng(seed + 1);
  for (int i = 0; i < 8; ++i) {
    out.push_back(c + rng.direction() * (10.0f * ext));
    out.push_back(c + rng.direction() * (1e3f * ext));
  }
  const std::size_t n = m.triangle_count();
  for (int i = 0; i < 24 && n > 0; ++i) {
    const std::size_t t = rng.below(n);
    if (!m.is_finite_triangle(t)) continue;
    const Triangle tri = m.triangle(t);
    const Vec3 nrm = cross(tri.v1 - tri.v0, tri.v2 - tri.v0);
    const float nl = length(nrm);
    const Vec3 centroid = (tri.v0 + tri.v1 + tri.v2) * (1.0f / 3.0f);
    out.push_back(tri.v0);
    out.push_back((tri.v1 + tri.v2) * 0.5f);
    out.push_back(centroid);
    if (nl > 0.0f)
      for (float f : {1e-2f, -1e-2f, 1e-5f, -1e-5f}) out.push_back(centroid + nrm * (f * ext / nl));
  }
  return out;
}

template <int W>
const detail::BvhScene<W>& bvh_of(const Scene& s) {
  return dynamic_cast<const detail::BvhScene<W>&>(s.impl());
}

}  // namespace

TEST_CASE_TEMPLATE("inside: the far-field error bound holds point by point", WT, Width<4>, Width<8>) {
  constexpr int W = WT::value;
  std::uint64_t seed = 100;
  for (const test::NamedMesh& nm : winding_meshes()) {
    CAPTURE(nm.name);
    const Scene s = Scene::build(nm.mesh, BuildOptions{.structure = Structure::bvh, .width = W});
    const auto& bvh = bvh_of<W>(s);
    const auto& a = bvh.arrays();
    for (Vec3 p : winding_points(nm.mesh, ++seed)) {
      CAPTURE(p.x);
      CAPTURE(p.y);
      CAPTURE(p.z);
      const double exact = detail::winding_number(nm.mesh, p);
      for (double rho : {0.25, 0.5, 0.8}) {
        CAPTURE(rho);
        const detail::WindingEstimate e = detail::winding_number_estimate<W>(a.nodes, a.blocks, bvh.winding_moments(), p, rho);
        CHECK(std::fabs(e.value - exact) <= e.error);
        CHECK(e.error < 1e30);
      }
    }
  }
}

TEST_CASE_TEMPLATE("inside: BVH contains equals the exact sum point by point", WT, Width<4>, Width<8>) {
  constexpr int W = WT::value;
  std::uint64_t seed = 200;
  for (const test::NamedMesh& nm : winding_meshes()) {
    CAPTURE(nm.name);
    const Scene s = Scene::build(nm.mesh, BuildOptions{.structure = Structure::bvh, .width = W});
    for (Vec3 p : winding_points(nm.mesh, ++seed)) {
      CAPTURE(p.x);
      CAPTURE(p.y);
      CAPTURE(p.z);
      const double exact = std::fabs(detail::winding_number(nm.mesh, p));
      if (std::fabs(exact - 0.5) <= detail::winding_margin) {
        continue;  // on the surface: either answer
      }
      CHECK(s.contains(p) == (exact > 0.5));
    }
  }
}

TEST_CASE("inside: far points use the hierarchy, near points stay exact") {
  const Mesh m = test::sphere(32, 64, 1.0f, {0, 0, 0}, 0.05f, 9);  // 4K triangles
  const Scene s = Scene::build(m, BuildOptions{.structure = Structure::bvh, .width = 8});
  const auto& bvh = bvh_of<8>(s);
  const auto& a = bvh.arrays();
  const auto far = detail::winding_number_estimate<8>(a.nodes, a.blocks, bvh.winding_moments(), {30, 0, 0}, detail::winding_rho);
  CHECK(far.near_triangles == 0);
  CHECK(far.far_clusters <= 8);
  CHECK(far.error < 0.01);
  const auto in = detail::winding_number_estimate<8>(a.nodes, a.blocks, bvh.winding_moments(), {0.1f, 0, 0}, detail::winding_rho);
  CHECK(in.near_triangles < m.triangle_count() / 4);
  CHECK(std::fabs(in.value - 1.0) <= in.error);
}

TEST_CASE("inside: loaded trees and concurrent first calls") {
  const Mesh m = test::sphere(20, 40, 1.0f, {0, 0, 0}, 0.1f, 10);
  const Scene built = Scene::build(m, BuildOptions{.structure = Structure::bvh, .width = 4});
  const std::vector<std::byte> bytes = serialize_scene(built);
  const std::vector<Vec3> pts = winding_points(m, 300);
  std::vector<int> expect;
  for (Vec3 p : pts) expect.push_back(built.contains(p) ? 1 : 0);
  for (int round = 0; round < 2; ++round) {
    const Scene loaded = load_scene_from_memory(bytes);  // moments computed after load, lazily
    std::vector<int> got[2];
    auto run = [&](int t) {
      for (Vec3 p : pts) got[t].push_back(loaded.contains(p) ? 1 : 0);
    };
    std::thread t0(run, 0), t1(run, 1);
    t0.join();
    t1.join();
    CHECK(got[0] == expect);
    CHECK(got[1] == expect);
  }
}
