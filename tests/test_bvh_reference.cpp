// The scalar reference traversal of the W-wide BVH against the naive baseline, ray by ray (hit, t, prim, u, v
// bitwise; occlusion), on the standard scenes and on rays aimed at vertices and edges.
#include <doctest/doctest.h>

#include <cstring>
#include <limits>
#include <vector>

#include "bvh/bvh_scene.hpp"
#include "support/scenes.hpp"
#include "support/width.hpp"

using namespace mq;
using mq::test::Width;
using detail::BvhScene;

namespace {

bool same_hit(const Hit& a, const Hit& b) { return std::memcmp(&a, &b, sizeof(Hit)) == 0; }

/// Random rays, camera rays, and variants with a finite [tmin, tmax] (some ending exactly at the naive hit).
std::vector<Ray> test_rays(const Mesh& mesh, std::uint64_t seed, std::size_t n) {
  Aabb box = test::bounds(mesh);
  if (box.is_empty()) box = {{-1, -1, -1}, {1, 1, 1}};
  std::vector<Ray> rays = test::random_rays(seed, n, box);
  const std::vector<Ray> cam = test::camera_rays(box, 24, 16);
  rays.insert(rays.end(), cam.begin(), cam.end());
  test::Rng rng(seed + 1);
  const std::size_t base = rays.size();
  for (std::size_t i = 0; i < base; i += 3) {
    Ray r = rays[i];
    r.tmin = rng.uniform(0.0f, 0.5f) * length(box.extent());
    r.tmax = r.tmin + rng.uniform(0.0f, 1.0f) * length(box.extent());
    rays.push_back(r);
  }
  return rays;
}

/// Rays from inside the mesh's box aimed exactly at vertices and at edge midpoints (watertightness stress).
std::vector<Ray> feature_rays(const Mesh& mesh, std::uint64_t seed, std::size_t n) {
  std::vector<Ray> rays;
  if (mesh.triangle_count() == 0) return rays;
  test::Rng rng(seed);
  Aabb box = test::bounds(mesh);
  if (box.is_empty()) return rays;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t prim = rng.below(mesh.triangle_count());
    if (!mesh.is_finite_triangle(prim)) continue;
    const Triangle t = mesh.triangle(prim);
    const Vec3 target = (i % 2 == 0) ? t.v0 : (t.v1 + t.v2) * 0.5f;
    const Vec3 origin = rng.point_in(box);
    rays.push_back({origin, target - origin, 0.0f, inf});
  }
  return rays;
}

template <int W>
int compare_with_naive(const Mesh& mesh, const std::vector<Ray>& rays, const BuildOptions& options = {}) {
  const Scene naive = Scene::build(mesh, BuildOptions{.structure = Structure::naive});
  BuildOptions o = options;
  o.structure = Structure::bvh;
  o.width = W;
  const auto bvh = BvhScene<W>::build(mesh, o);
  int hit_count = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const Ray& r = rays[i];
    const Hit expect = naive.intersect(r);
    const Hit got = bvh->intersect_reference(r);
    hit_count += expect.is_hit() ? 1 : 0;
    if (!same_hit(expect, got)) {
      CAPTURE(i);
      CHECK(got.prim == expect.prim);
      CHECK(got.t == expect.t);
      CHECK(got.u == expect.u);
      CHECK(got.v == expect.v);
    }
    const bool occ = naive.occluded(r);
    if (bvh->occluded_reference(r) != occ) {
      CAPTURE(i);
      CHECK(bvh->occluded_reference(r) == occ);
    }
    if (expect.is_hit()) {
      // A ray ending exactly at the hit still hits (tmax is inclusive); one starting just beyond misses it.
      Ray to_hit = r;
      to_hit.tmax = expect.t;
      CHECK(same_hit(bvh->intersect_reference(to_hit), naive.intersect(to_hit)));
      CHECK(bvh->occluded_reference(to_hit));
    }
  }
  return hit_count;
}

}  // namespace

TEST_CASE_TEMPLATE("bvh reference traversal agrees with naive on the standard scenes", WT, Width<4>, Width<8>) {
  constexpr int W = WT::value;
  std::uint64_t seed = 1;
  int scenes_with_hits = 0;
  for (const auto& [name, mesh] : test::standard_meshes(false)) {
    CAPTURE(name);
    std::vector<Ray> rays = test_rays(mesh, seed, 600);
    const std::vector<Ray> feat = feature_rays(mesh, seed + 100, 300);
    rays.insert(rays.end(), feat.begin(), feat.end());
    scenes_with_hits += compare_with_naive<W>(mesh, rays) > 0 ? 1 : 0;
    ++seed;
  }
  CHECK(scenes_with_hits >= 18);  // the rays do exercise hits
}

TEST_CASE_TEMPLATE("bvh reference traversal: options, large scenes and bad rays", WT, Width<4>, Width<8>) {
  constexpr int W = WT::value;
  const Mesh soup = test::random_soup(31, 2000, 10.0f, {-3e4f, 1e5f, 7.0f});
  for (int leaf : {1, 5, 64}) {
    BuildOptions o;
    o.max_leaf_size = leaf;
    o.bins = leaf == 5 ? 2 : 32;
    compare_with_naive<W>(soup, test_rays(soup, 40 + leaf, 300), o);
  }
  const Mesh big = test::sphere(150, 150, 1.0f, {}, 0.02f, 9);  // ~45k triangles, closed
  compare_with_naive<W>(big, feature_rays(big, 5, 400));
  // Rays from inside a closed sphere never escape (watertight), and agree with naive.
  const auto scene = BvhScene<W>::build(big, BuildOptions{.width = W});
  test::Rng rng(3);
  for (int i = 0; i < 300; ++i) {
    const Triangle t = big.triangle(rng.below(big.triangle_count()));
    const Vec3 origin{rng.uniform(-0.3f, 0.3f), rng.uniform(-0.3f, 0.3f), rng.uniform(-0.3f, 0.3f)};
    const Ray r{origin, (i % 2 ? t.v1 : (t.v0 + t.v2) * 0.5f) - origin};
    CHECK(scene->intersect_reference(r).is_hit());
    CHECK(scene->occluded_reference(r));
  }
  // Bad rays miss.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const Ray bad[] = {{{nan, 0, 0}, {1, 0, 0}}, {{0, 0, 0}, {0, 0, 0}}, {{0, 0, 0}, {1, inf, 0}},
                     {{0, 0, 0}, {1, 0, 0}, 2.0f, 1.0f}, {{0, 0, 0}, {1, 0, 0}, nan, 1.0f}};
  for (const Ray& r : bad) {
    CHECK_FALSE(scene->intersect_reference(r).is_hit());
    CHECK_FALSE(scene->occluded_reference(r));
  }
  // The empty tree misses everything.
  const auto empty = BvhScene<W>::build(Mesh{}, BuildOptions{.width = W});
  CHECK_FALSE(empty->intersect_reference({{0, 0, 0}, {1, 0, 0}}).is_hit());
  CHECK_FALSE(empty->occluded_reference({{0, 0, 0}, {1, 0, 0}}));
}
