// contains / signed_distance (generalized winding number) on closed meshes, for every structure.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "meshquery/meshquery.hpp"
#include "support/scenes.hpp"

namespace {

using namespace mq;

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
