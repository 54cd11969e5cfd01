// Many threads querying one const scene get exactly the single-thread answers (run under ThreadSanitizer by
// tools/run.sh sanitize: the test names contain "concurrency"). Under TSan the batch API runs on the std::thread
// executor backend (build/executor.hpp), so TSan checks its parallel paths too, with no suppressions.
#include <doctest/doctest.h>

#include <algorithm>
#include <cstring>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include "bvh/bvh_scene.hpp"
#include "kdtree/kdtree_scene.hpp"
#include "support/scenes.hpp"
#include "support/structures.hpp"

using namespace mq;

namespace {

bool same_hit(const Hit& a, const Hit& b) { return std::memcmp(&a, &b, sizeof(Hit)) == 0; }
bool same_point(const ClosestPoint& a, const ClosestPoint& b) { return std::memcmp(&a, &b, sizeof(a)) == 0; }

// The structure's arrays as bytes: equal bytes = the same tree.
std::vector<std::byte> tree_bytes(const Scene& scene) {
  std::vector<std::byte> out;
  auto append = [&](auto span) {
    const auto bytes = std::as_bytes(span);
    out.insert(out.end(), bytes.begin(), bytes.end());
  };
  if (const auto* b8 = dynamic_cast<const detail::BvhScene<8>*>(&scene.impl())) {
    append(std::span(b8->arrays().nodes)), append(std::span(b8->arrays().blocks));
  } else if (const auto* b4 = dynamic_cast<const detail::BvhScene<4>*>(&scene.impl())) {
    append(std::span(b4->arrays().nodes)), append(std::span(b4->arrays().blocks));
  } else if (const auto* kd = dynamic_cast<const detail::KdTreeScene*>(&scene.impl())) {
    append(std::span(kd->arrays().nodes)), append(std::span(kd->arrays().prim_indices));
  }
  return out;
}

}  // namespace

TEST_CASE("concurrency: threads sharing one scene get the single-thread answers") {
  const Mesh mesh = test::sphere(20, 40, 1.0f, {}, 0.05f, 11);
  const Aabb box = test::bounds(mesh);
  const std::vector<Ray> rays = test::random_rays(5, 2000, box);
  const std::vector<Vec3> points = test::random_points(6, 500, box);
  for (const auto& config : test::all_structures()) {
    CAPTURE(config.name);
    const Scene scene = Scene::build(mesh, config.options);
    std::vector<Hit> expected_hits(rays.size());
    std::vector<std::uint8_t> expected_occluded(rays.size());
    std::vector<ClosestPoint> expected_points(points.size());
    for (std::size_t i = 0; i < rays.size(); ++i) {
      expected_hits[i] = scene.intersect(rays[i]);
      expected_occluded[i] = scene.occluded(rays[i]) ? 1 : 0;
    }
    for (std::size_t i = 0; i < points.size(); ++i) expected_points[i] = scene.closest_point(points[i]);

    constexpr int thread_count = 4;
    std::vector<int> mismatches(thread_count, 0);
    std::vector<std::thread> threads;
    for (int t = 0; t < thread_count; ++t) {
      threads.emplace_back([&, t] {
        int bad = 0;
        // Half the threads use single queries, half the (internally parallel) batch API.
        if (t % 2 == 0) {
          for (std::size_t i = 0; i < rays.size(); ++i) {
            bad += !same_hit(scene.intersect(rays[i]), expected_hits[i]);
            bad += (scene.occluded(rays[i]) ? 1 : 0) != expected_occluded[i];
          }
          for (std::size_t i = 0; i < points.size(); ++i) bad += !same_point(scene.closest_point(points[i]), expected_points[i]);
        } else {
          std::vector<Hit> hits(rays.size());
          std::vector<std::uint8_t> occluded(rays.size());
          std::vector<ClosestPoint> closest(points.size());
          scene.intersect(rays, hits, {.threads = 2});
          scene.occluded(rays, occluded, {.threads = 2});
          scene.closest_points(points, closest, inf, {.threads = 2});
          for (std::size_t i = 0; i < rays.size(); ++i) {
            bad += !same_hit(hits[i], expected_hits[i]);
            bad += occluded[i] != expected_occluded[i];
          }
          for (std::size_t i = 0; i < points.size(); ++i) bad += !same_point(closest[i], expected_points[i]);
        }
        mismatches[t] = bad;
      });
    }
    for (auto& th : threads) th.join();
    for (int t = 0; t < thread_count; ++t) CHECK(mismatches[t] == 0);
  }
}

// Small enough for ThreadSanitizer, large enough for every parallel path of the builders: parallel binning
// (>= 65536 references), parallel subtree tasks (>= 4096), the KD-tree's parallel_invoke (>= 8192).
TEST_CASE("concurrency: parallel builds, several at once, give the one-thread tree") {
  const Mesh meshes[] = {test::random_soup(31, 70000, 1.0f, {}, 0.02f), test::sphere(64, 128, 1.0f, {}, 0.02f, 3)};
  for (const Mesh& mesh : meshes) {
    for (const auto& config : test::all_structures()) {
      if (config.options.structure != Structure::bvh && config.options.structure != Structure::kdtree) continue;
      if (config.options.structure == Structure::kdtree && mesh.triangle_count() > 20000) continue;  // slow to build
      CAPTURE(config.name);
      BuildOptions one = config.options;
      one.threads = 1;
      const std::vector<std::byte> want = tree_bytes(Scene::build(mesh, one));
      REQUIRE(!want.empty());
      // Two builders at once, each on its own thread count, each internally parallel.
      constexpr int builders = 2;
      std::vector<std::vector<std::byte>> got(builders);
      std::vector<std::thread> threads;
      for (int b = 0; b < builders; ++b)
        threads.emplace_back([&, b] {
          BuildOptions o = config.options;
          o.threads = 2 + b;
          got[b] = tree_bytes(Scene::build(mesh, o));
        });
      for (auto& th : threads) th.join();
      for (int b = 0; b < builders; ++b) CHECK(got[b] == want);
    }
  }
}

// A built scene is immutable: Scene has no member that changes its structure (only the static build and
// assignment, which swaps in another shared structure), and every query is const. So "building while querying the
// same object" cannot happen: rebuilding a Scene variable while another thread queries a copy of it leaves that
// copy's structure alive and its answers unchanged (TSan sees no race).
TEST_CASE("concurrency: a built scene is immutable; reassigning a Scene while a copy is queried changes nothing") {
  static_assert(std::is_same_v<decltype(std::declval<const Scene&>().impl()), const detail::SceneImpl&>);
  const Mesh first = test::sphere(12, 24, 1.0f, {}, 0.05f, 3), second = test::random_soup(9, 3000);
  const std::vector<Ray> rays = test::random_rays(8, 1000, test::bounds(first));
  for (const auto& config : test::all_structures()) {
    CAPTURE(config.name);
    Scene shared = Scene::build(first, config.options);
    std::vector<Hit> want(rays.size());
    for (std::size_t i = 0; i < rays.size(); ++i) want[i] = shared.intersect(rays[i]);
    int mismatches = 0;
    std::thread reader([&, copy = shared] {
      for (int round = 0; round < 3; ++round)
        for (std::size_t i = 0; i < rays.size(); ++i) mismatches += !same_hit(copy.intersect(rays[i]), want[i]);
    });
    for (int round = 0; round < 3; ++round) shared = Scene::build(round % 2 ? first : second, config.options);
    reader.join();
    CHECK(mismatches == 0);
  }
}
