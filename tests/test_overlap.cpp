// Mesh-mesh queries (collide, intersects, self_intersections) checked pair by pair against all-pairs brute force
// with the same exact triangle-triangle test; BVH widths 4 and 8 on either side, transforms, non-BVH scenes.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
#include <vector>

#include "meshquery/meshquery.hpp"
#include "query/overlap_connectivity.hpp"
#include "query/overlap_plane_filter.hpp"
#include "support/scenes.hpp"
#include "support/width.hpp"

namespace {

using namespace mq;
using mq::test::Width;

Scene bvh(const Mesh& m, int width) { return Scene::build(m, BuildOptions{.structure = Structure::bvh, .width = width}); }

bool intersect(const Triangle& a, const Triangle& b) {
  return triangles_intersect(a.v0, a.v1, a.v2, b.v0, b.v1, b.v2);
}

Triangle moved(const Triangle& t, const Transform& x) {
  return {x.apply_point(t.v0), x.apply_point(t.v1), x.apply_point(t.v2)};
}

std::vector<PrimPair> brute_collide(const Mesh& a, const Mesh& b, const Transform& b_to_a) {
  std::vector<PrimPair> out;
  for (std::uint32_t i = 0; i < a.triangle_count(); ++i)
    for (std::uint32_t j = 0; j < b.triangle_count(); ++j)
      if (intersect(a.triangle(i), moved(b.triangle(j), b_to_a))) out.push_back({i, j});
  return out;
}

std::vector<PrimPair> brute_self(const Mesh& m) {
  std::vector<PrimPair> out;
  const std::vector<std::uint8_t> degenerate = detail::degenerate_triangles(m);
  for (std::uint32_t i = 0; i < m.triangle_count(); ++i)
    for (std::uint32_t j = i + 1; j < m.triangle_count(); ++j) {
      if (detail::meets_beyond_shared(m, degenerate, i, j)) out.push_back({i, j});
    }
  return out;
}

/// A rotation about a tilted axis by `angle`, then a translation.
Transform rigid(float angle, Vec3 t) {
  const float c = std::cos(angle), s = std::sin(angle);
  const Vec3 k{0.48f, 0.6f, 0.64f};  // unit axis
  Transform x;
  const float K[3][3] = {{0, -k.z, k.y}, {k.z, 0, -k.x}, {-k.y, k.x, 0}};
  for (int r = 0; r < 3; ++r)
    for (int q = 0; q < 3; ++q) {
      float kk = 0;
      for (int m = 0; m < 3; ++m) kk += K[r][m] * K[m][q];
      x.m[r][q] = (r == q ? 1.0f : 0.0f) + s * K[r][q] + (1 - c) * kk;
    }
  x.m[0][3] = t.x, x.m[1][3] = t.y, x.m[2][3] = t.z;
  return x;
}

/// Welds a soup into an indexed mesh by exact position equality (so subdivided triangles share vertices).
Mesh weld(const Mesh& soup) {
  std::map<std::tuple<float, float, float>, std::uint32_t> ids;
  std::vector<Vec3> pos;
  std::vector<std::uint32_t> idx;
  for (std::size_t t = 0; t < soup.triangle_count(); ++t)
    for (std::uint32_t k = 0; k < 3; ++k) {
      const Vec3 p = soup.positions()[soup.indices()[3 * t + k]];
      auto [it, fresh] = ids.try_emplace({p.x, p.y, p.z}, static_cast<std::uint32_t>(pos.size()));
      if (fresh) pos.push_back(p);
      idx.push_back(it->second);
    }
  return Mesh::from_indexed(pos, idx);
}

}  // namespace

TEST_CASE_TEMPLATE("overlap: collide equals brute force pair by pair", T, Width<4>, Width<8>) {
  for (std::uint64_t seed = 0; seed < 5; ++seed) {
    CAPTURE(seed);
    const Mesh a = test::random_soup(10 + seed, 150 + 100 * seed), b = test::random_soup(40 + seed, 120 + 80 * seed);
    for (const Transform& x : {Transform{}, rigid(0.4f + seed, {0.05f, -0.1f, 0.02f}), rigid(2.0f, {0.3f, 0.2f, 0.1f})}) {
      const std::vector<PrimPair> want = brute_collide(a, b, x);
      for (int wb : {4, 8}) {
        CAPTURE(wb);
        const Scene sa = bvh(a, T::value), sb = bvh(b, wb);
        CHECK(collide(sa, sb, x) == want);
        CHECK(intersects(sa, sb, x) == !want.empty());
      }
      // Fast (Morton-order) builds, alone and against a standard build.
      const BuildOptions fast{.structure = Structure::bvh, .width = T::value, .quality = BuildQuality::fast};
      const Scene fa = Scene::build(a, fast), fb = Scene::build(b, fast);
      CHECK(collide(fa, fb, x) == want);
      CHECK(collide(fa, bvh(b, 8), x) == want);
      CHECK(intersects(fa, fb, x) == !want.empty());
    }
  }
}

TEST_CASE("overlap: the plane-side prefilter only rejects pairs the exact test rejects") {
  // plane_separated(a, b) must imply !triangles_intersect(a, b): checked on random pairs at every scale, and on
  // the hard cases of the error bound (corners a hair off the other plane, shared corners and edges, coplanar and
  // degenerate triangles); it must also reject most clearly separated pairs, or it would be useless.
  mq::test::Rng rng(11);
  long rejected = 0, separated_far = 0, far = 0, intersecting = 0;
  for (float scale : {1e-30f, 1e-12f, 1e-3f, 1.0f, 1e3f, 1e9f, 1e18f}) {
    for (float offset : {0.0f, 1e3f}) {
      CAPTURE(scale);
      CAPTURE(offset);
      const Vec3 o{offset * scale, -0.5f * offset * scale, 0.25f * offset * scale};
      auto corner = [&] { return o + Vec3{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)} * scale; };
      for (int trial = 0; trial < 4000; ++trial) {
        Triangle a{corner(), corner(), corner()}, b{corner(), corner(), corner()};
        const int kind = int(rng.below(8));
        // q moved by h along a's unit normal (the normal in double: it under- or overflows float at the extremes)
        auto lift = [&](Vec3 q, float h) {
          const double ux = double(a.v1.x) - a.v0.x, uy = double(a.v1.y) - a.v0.y, uz = double(a.v1.z) - a.v0.z;
          const double vx = double(a.v2.x) - a.v0.x, vy = double(a.v2.y) - a.v0.y, vz = double(a.v2.z) - a.v0.z;
          const double nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
          const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
          if (!(len > 0.0)) return q;
          return Vec3{float(q.x + nx / len * h), float(q.y + ny / len * h), float(q.z + nz / len * h)};
        };
        if (kind == 1) {  // b's corners a few ulp-ish off a's plane, on one side
          for (Vec3* q : {&b.v0, &b.v1, &b.v2}) {
            const Vec3 in = a.v0 + (a.v1 - a.v0) * rng.uniform(-1, 2) + (a.v2 - a.v0) * rng.uniform(-1, 2);
            *q = lift(in, scale * 1e-6f * rng.uniform(0, 1));
          }
        }
        if (kind == 2) b.v0 = a.v1;                      // a shared corner
        if (kind == 3) b.v0 = a.v1, b.v1 = a.v2;         // a shared edge
        if (kind == 4) b = {a.v0, a.v1, lift(a.v2, scale * 1e-7f)};  // nearly the same triangle
        if (kind == 5) a.v2 = a.v0 + (a.v1 - a.v0) * 0.5f;  // a collinear (degenerate) triangle
        if (kind == 7) a.v0.z = a.v1.z = a.v2.z = b.v0.z = b.v1.z = b.v2.z = o.z;  // coplanar (exactly)
        if (kind == 6) {  // b entirely on one side, far: must be rejected
          const float h = scale * rng.uniform(0.5f, 2.0f);
          b = {lift(a.v0, h) + (b.v0 - o) * 0.1f, lift(a.v1, h) + (b.v1 - o) * 0.1f, lift(a.v2, h) + (b.v2 - o) * 0.1f};
        }
        const bool exact = triangles_intersect(a.v0, a.v1, a.v2, b.v0, b.v1, b.v2);
        const bool cut = detail::plane_separated(a, b);
        intersecting += exact;
        if (cut) {
          ++rejected;
          CHECK_FALSE(exact);
        }
        if (kind == 6 && !exact) {
          ++far;
          separated_far += cut;
        }
      }
    }
  }
  CHECK(intersecting > 1000);
  CHECK(rejected > 20000);
  CHECK(separated_far > far * 9 / 10);
}

TEST_CASE_TEMPLATE("overlap: touching, coplanar, identical and far meshes", T, Width<4>, Width<8>) {
  const Mesh g = test::grid(8, 8);
  // Identical meshes: every triangle meets itself and its neighbours.
  CHECK(collide(bvh(g, T::value), bvh(g, 8)) == brute_collide(g, g, {}));
  // Coplanar, overlapping: the same grid shifted by a third of a cell in its plane.
  {
    Transform x;
    x.m[0][3] = 1.0f / 24.0f;
    x.m[1][3] = 1.0f / 48.0f;
    const auto want = brute_collide(g, g, x);
    CHECK(!want.empty());
    CHECK(collide(bvh(g, T::value), bvh(g, 4), x) == want);
  }
  // Touching: a grid standing on the first one along y = 0.5 (an edge on its faces), and one moved just off.
  {
    Transform up;  // rotate the grid into the xz plane, then move it to y = 0.5
    up.m[1][1] = 0, up.m[1][2] = -1, up.m[2][1] = 1, up.m[2][2] = 0, up.m[1][3] = 0.5f;
    const auto want = brute_collide(g, g, up);
    CHECK(!want.empty());
    CHECK(collide(bvh(g, T::value), bvh(g, T::value), up) == want);
    up.m[2][3] = 1e-3f;
    CHECK(collide(bvh(g, T::value), bvh(g, T::value), up).empty());
    CHECK_FALSE(intersects(bvh(g, T::value), bvh(g, T::value), up));
  }
  // Far apart, and empty scenes.
  Transform far;
  far.m[0][3] = 10;
  CHECK(collide(bvh(g, T::value), bvh(g, 8), far).empty());
  CHECK(collide(bvh(Mesh{}, T::value), bvh(g, 8)).empty());
  CHECK_FALSE(intersects(bvh(g, T::value), Scene()));
}

TEST_CASE("overlap: non-BVH scenes and thread counts give the same pairs") {
  const Mesh a = test::random_soup(3, 600), b = test::random_soup(4, 500);
  const Transform x = rigid(0.7f, {0.02f, 0.01f, 0.0f});
  const auto want = brute_collide(a, b, x);
  const Scene naive = Scene::build(a, BuildOptions{.structure = Structure::naive});
  const Scene boxed = Scene::build(b, BuildOptions{.structure = Structure::bbox});
  CHECK(collide(naive, boxed, x) == want);
  CHECK(collide(naive, bvh(b, 4), x) == want);
  for (int threads : {1, 2}) CHECK(collide(bvh(a, 8), bvh(b, 8), x, QueryOptions{.threads = threads}) == want);
  CHECK(self_intersections(naive) == brute_self(a));
}

TEST_CASE_TEMPLATE("overlap: self-intersections", T, Width<4>, Width<8>) {
  // A closed sphere, and a twice-subdivided flat triangle at any scale: none.
  CHECK(self_intersections(bvh(test::sphere(24, 48), T::value)).empty());
  for (float scale : {1e-3f, 1.0f, 1e3f, 1e6f}) {
    CAPTURE(scale);
    const Mesh tri = Mesh::from_soup(std::vector<Vec3>{{0, 0, 0}, {scale, 0.1f * scale, 0.3f * scale},
                                                       {0.2f * scale, 0.9f * scale, -0.4f * scale}});
    const Mesh flat = weld(test::subdivide(tri, 2));
    REQUIRE(flat.triangle_count() == 16);
    REQUIRE(flat.vertex_count() == 15);
    CHECK(self_intersections(bvh(flat, T::value)).empty());
  }
  // Random soups (no shared indices) and a sphere whose north pole is pulled through its south side (its fan
  // crosses the far side and its own neighbours): equal to brute force.
  const Mesh soup = test::random_soup(21, 400);
  CHECK(self_intersections(bvh(soup, T::value)) == brute_self(soup));
  const Mesh sphere = test::sphere(10, 20, 1.0f, {}, 0.1f, 5);
  std::vector<Vec3> pos(sphere.positions().begin(), sphere.positions().end());
  pos[0] = {0.1f, 0.05f, -1.5f};
  const Mesh crumpled = Mesh::from_indexed(pos, sphere.indices());
  const auto want = brute_self(crumpled);
  CHECK(!want.empty());
  CHECK(self_intersections(bvh(crumpled, T::value)) == want);
  for (int threads : {1, 2}) CHECK(self_intersections(bvh(crumpled, T::value), QueryOptions{.threads = threads}) == want);
}

TEST_CASE("overlap: self-intersection policy for triangles sharing vertices") {
  const auto self = [](std::vector<Vec3> pos, std::vector<std::uint32_t> idx) {
    return self_intersections(Scene::build(Mesh::from_indexed(pos, idx), BuildOptions{.width = 4}));
  };
  const std::vector<PrimPair> one{{0, 1}}, none;
  // Shared vertex 0 only.
  CHECK(self({{0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {1, 1, -1}, {1, 1, 1}}, {0, 1, 2, 0, 3, 4}) == one);  // pierces
  CHECK(self({{0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {-1, -1, -1}, {-1, -1, 1}}, {0, 1, 2, 0, 3, 4}) == none);  // vertex
  CHECK(self({{0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {2, 1, 0}, {1, 2, 0}}, {0, 1, 2, 0, 3, 4}) == one);  // coplanar wedge
  CHECK(self({{0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {-2, 0, 0}, {0, -2, 0}}, {0, 1, 2, 0, 3, 4}) == none);
  CHECK(self({{0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {3, 0, 0}, {3, 1, 0}}, {0, 1, 2, 0, 3, 4}) == one);  // along an edge
  // Far vertex of one triangle touching the other: not only the shared vertex.
  CHECK(self({{0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {0.5f, 0.5f, 0}, {0, 0, 3}}, {0, 1, 2, 0, 3, 4}) == one);
  // Shared edge 0-1.
  CHECK(self({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.5f, 0.5f, 0}}, {0, 1, 2, 0, 1, 3}) == one);   // folded flat
  CHECK(self({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.5f, -0.5f, 0}}, {0, 1, 2, 0, 1, 3}) == none);  // flat, opposite
  CHECK(self({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.5f, 0.5f, 0.5f}}, {0, 1, 2, 0, 1, 3}) == none);  // bent
  CHECK(self({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {-3, 3, 0}}, {0, 1, 2, 0, 1, 3}) == one);  // folded, edges cross
  // The same positions as a soup (no shared indices): touching counts.
  CHECK(self({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 0}, {1, 0, 0}, {0.5f, -0.5f, 0}}, {0, 1, 2, 3, 4, 5}) == one);
}
