#pragma once
// The checks of the tree fuzzers, shared with their replay test (tests/test_fuzz_replay.cpp) and the loader tests:
// answers_like_naive: a tree loaded with Validation::full must answer exactly like the naive baseline built from the
// file's own mesh (the full proof's promise), ray by ray and point by point; exercise_queries: a tree loaded with
// Validation::integrity may answer wrongly when crafted, but every query must run safely (no crash, no sanitizer
// report, termination).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "meshquery/meshquery.hpp"

namespace mq_fuzz {
namespace tree_query_detail {

// Same relation as tests/test_cross_structure.cpp: same prim or an exact tie in t, t within a few ulp.
inline bool same_hit(const mq::Hit& got, const mq::Hit& want) {
  if (got.is_hit() != want.is_hit()) return false;
  if (!got.is_hit()) return got.t == mq::inf;
  const float tol = 8.0f * std::numeric_limits<float>::epsilon() * std::abs(want.t);
  if (!(std::abs(got.t - want.t) <= tol)) return false;
  return got.prim == want.prim || got.t == want.t;
}

inline bool same_closest(const mq::ClosestPoint& got, const mq::ClosestPoint& want, float scale) {
  if (got.is_found() != want.is_found()) return false;
  if (!got.is_found()) return got.distance == mq::inf;
  if (!std::isfinite(want.distance)) return got.distance == want.distance;
  return std::abs(got.distance - want.distance) <= 1e-5f * std::max(scale, want.distance);
}

// Query probes derived from the mesh: the centroids of up to 16 triangles spread over it, and its vertices.
inline std::vector<mq::Vec3> probe_targets(const mq::Mesh& mesh) {
  std::vector<mq::Vec3> targets = {{0, 0, 0}, {1, 1, 1}, {-1, 0.5f, 2}};
  const std::size_t n = mesh.triangle_count();
  for (std::size_t k = 0; k < 16 && k < n; ++k) {
    const mq::Triangle t = mesh.triangle(k * n / std::min<std::size_t>(n, 16));
    targets.push_back((t.v0 + t.v1 + t.v2) * (1.0f / 3.0f));
    targets.push_back(t.v1);
  }
  return targets;
}

}  // namespace tree_query_detail

/// Runs every query kind on `scene` (a loaded tree, possibly crafted) over probes around its mesh and returns a
/// value that depends on every answer (so nothing is optimised away): single rays (closest and any hit), ray batches
/// through every kernel, closest points (single, batch, with a radius), radius queries, signed distance, contains
/// (the BVH's winding-number moments), collisions with itself (mesh-mesh, transformed) and self-intersections.
inline std::uint64_t exercise_queries(const mq::Scene& scene) {
  using namespace tree_query_detail;
  std::vector<mq::Vec3> targets = probe_targets(scene.mesh());
  targets.push_back({1e30f, -1e30f, 0.0f});
  targets.push_back({std::numeric_limits<float>::quiet_NaN(), 0.0f, 0.0f});
  std::uint64_t digest = scene.stats().nodes;
  std::vector<mq::Ray> rays;
  const mq::Vec3 offsets[] = {{3, 1.5f, -2}, {-2, 4, 1}, {0.5f, -1, 5}, {0, 0, 1e-3f}};
  for (const mq::Vec3& t : targets)
    for (const mq::Vec3& off : offsets) rays.push_back({t + off, -1.0f * off, 0.0f, mq::inf});
  while (rays.size() % 16 != 0) rays.push_back(rays[rays.size() % 4]);  // whole packets too
  for (const mq::Ray& r : rays) digest += scene.intersect(r).prim + scene.occluded(r);
  for (mq::Kernel k : {mq::Kernel::automatic, mq::Kernel::single, mq::Kernel::packet8, mq::Kernel::packet16}) {
    std::vector<mq::Hit> hits(rays.size());
    std::vector<std::uint8_t> occluded(rays.size());
    scene.intersect(rays, hits, {k, 1});
    scene.occluded(rays, occluded, {k, 1});
    for (std::size_t i = 0; i < rays.size(); ++i) digest += hits[i].prim + occluded[i];
  }
  std::vector<mq::ClosestPoint> closest(targets.size());
  scene.closest_points(targets, closest, mq::inf, {mq::Kernel::automatic, 1});
  for (const mq::ClosestPoint& c : closest) digest += c.prim;
  for (const mq::Vec3& t : targets) {
    const mq::Vec3 p = t + mq::Vec3{0.1f, 0.2f, 0.3f};
    digest += scene.closest_point(p).prim + scene.closest_point(p, 0.5f).prim;
    digest += scene.triangles_within(p, 0.25f).size() + scene.triangles_within(t, 2.0f).size();
    digest += static_cast<std::uint64_t>(scene.contains(p)) + static_cast<std::uint64_t>(std::isnan(scene.signed_distance(p)));
  }
  mq::Transform shifted;
  shifted.m[0][3] = 0.05f, shifted.m[1][3] = -0.02f;
  digest += mq::collide(scene, scene, {}, {mq::Kernel::automatic, 1}).size();
  digest += mq::collide(scene, scene, shifted, {mq::Kernel::automatic, 1}).size();
  digest += static_cast<std::uint64_t>(mq::intersects(scene, scene, shifted));
  digest += mq::self_intersections(scene, {mq::Kernel::automatic, 1}).size();
  return digest;
}

/// True when `scene` (a loaded tree) answers every probe like the naive baseline over its own mesh: closest hits
/// through every ray kernel, occlusion, closest points with and without a radius, radius queries.
inline bool answers_like_naive(const mq::Scene& scene) {
  using namespace tree_query_detail;
  const mq::Mesh& mesh = scene.mesh();
  const mq::Scene naive = mq::Scene::build(mesh, {.structure = mq::Structure::naive, .threads = 1});
  const std::vector<mq::Vec3> targets = probe_targets(mesh);
  mq::Aabb box;
  for (const mq::Vec3& p : targets)
    if (mq::is_usable(p)) box.grow(p);
  const float scale = box.is_empty() ? 1.0f : mq::length(box.extent()) + mq::length(box.hi) + 1.0f;

  std::vector<mq::Ray> rays;
  const mq::Vec3 offsets[] = {{3, 1.5f, -2}, {-2, 4, 1}, {0.5f, -1, 5}};
  for (const mq::Vec3& t : targets)
    for (const mq::Vec3& off : offsets) {
      const mq::Vec3 o = t + off * scale;
      rays.push_back({o, t - o, 0.0f, mq::inf});
    }
  std::vector<mq::Hit> want(rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i) {
    want[i] = naive.intersect(rays[i]);
    if (!same_hit(scene.intersect(rays[i]), want[i])) return false;
    if (scene.occluded(rays[i]) != naive.occluded(rays[i])) return false;
  }
  for (mq::Kernel k : {mq::Kernel::single, mq::Kernel::packet8, mq::Kernel::packet16}) {
    std::vector<mq::Hit> got(rays.size());
    scene.intersect(rays, got, {k, 1});
    for (std::size_t i = 0; i < rays.size(); ++i)
      if (!same_hit(got[i], want[i])) return false;
  }
  for (const mq::Vec3& t : targets) {
    const mq::Vec3 p = t + mq::Vec3{0.1f, 0.2f, 0.3f} * scale * 0.01f;
    const float r = 0.05f * scale;
    if (!same_closest(scene.closest_point(p), naive.closest_point(p), scale)) return false;
    if (!same_closest(scene.closest_point(p, r), naive.closest_point(p, r), scale)) return false;
    if (scene.triangles_within(p, r) != naive.triangles_within(p, r)) return false;
  }
  return true;
}

}  // namespace mq_fuzz
