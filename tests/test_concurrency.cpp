// Many threads querying one const scene get exactly the single-thread answers (run under ThreadSanitizer by
// tools/run.sh sanitize: the test names contain "concurrency").
#include <doctest/doctest.h>

#include <cstring>
#include <thread>
#include <vector>

#include "support/scenes.hpp"
#include "support/structures.hpp"

using namespace mq;

namespace {

// Under ThreadSanitizer only the single-query paths run: Debian's libtbb is not instrumented, so TSan cannot see
// how TBB hands batch work between threads and reports false races there (see tools/tsan.supp).
#ifdef __SANITIZE_THREAD__
constexpr bool check_batch_paths = false;
#else
constexpr bool check_batch_paths = true;
#endif

bool same_hit(const Hit& a, const Hit& b) { return std::memcmp(&a, &b, sizeof(Hit)) == 0; }
bool same_point(const ClosestPoint& a, const ClosestPoint& b) { return std::memcmp(&a, &b, sizeof(a)) == 0; }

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
        if (t % 2 == 0 || !check_batch_paths) {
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
