// Every structure (naive, bbox, bvh4, bvh8, kdtree; the BVHs also from fast builds) answers every query like the naive baseline, ray by ray and
// point by point, on the standard test scenes (including the degenerate and hostile ones).
#include <doctest/doctest.h>

#include <cmath>
#include <limits>

#include "support/scenes.hpp"
#include "support/structures.hpp"

using namespace mq;

namespace {

// Same prim, or an exact tie in t between two prims; t within a few ulp.
bool same_hit(const Hit& got, const Hit& want) {
  if (got.is_hit() != want.is_hit()) return false;
  if (!got.is_hit()) return got.t == inf;
  const float tol = 8.0f * std::numeric_limits<float>::epsilon() * std::abs(want.t);
  if (std::abs(got.t - want.t) > tol) return false;
  return got.prim == want.prim || got.t == want.t;
}

bool same_closest(const ClosestPoint& got, const ClosestPoint& want, float scale) {
  if (got.is_found() != want.is_found()) return false;
  if (!got.is_found()) return got.distance == inf;
  const float tol = 1e-5f * std::max(scale, want.distance);
  return std::abs(got.distance - want.distance) <= tol;
}

}  // namespace

TEST_CASE("cross-structure: rays and closest points equal the naive baseline on the standard scenes") {
  for (const auto& [name, mesh] : test::standard_meshes()) {
    CAPTURE(name);
    const Aabb box = test::bounds(mesh);
    std::vector<Ray> rays = test::random_rays(17, 400, box);
    const std::vector<Ray> camera = test::camera_rays(box, 16, 16);
    rays.insert(rays.end(), camera.begin(), camera.end());
    const std::vector<Vec3> points = test::random_points(18, 100, box);
    const float scale = box.is_empty() ? 1.0f : length(box.extent()) + length(box.hi);
    const Scene naive = Scene::build(mesh, {.structure = Structure::naive});
    for (const auto& config : test::all_structures_and_fast_builds()) {
      CAPTURE(config.name);
      const Scene scene = Scene::build(mesh, config.options);
      int ray_mismatches = 0, occlusion_mismatches = 0, point_mismatches = 0;
      for (const Ray& r : rays) {
        ray_mismatches += !same_hit(scene.intersect(r), naive.intersect(r));
        occlusion_mismatches += scene.occluded(r) != naive.occluded(r);
      }
      for (const Vec3& p : points) point_mismatches += !same_closest(scene.closest_point(p), naive.closest_point(p), scale);
      CHECK(ray_mismatches == 0);
      CHECK(occlusion_mismatches == 0);
      CHECK(point_mismatches == 0);
    }
  }
}
