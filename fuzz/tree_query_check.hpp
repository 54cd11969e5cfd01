#pragma once
// The check of the tree_query fuzzer, shared with its replay test (tests/test_fuzz_replay.cpp): a loaded tree must
// answer exactly like the naive baseline built from the file's own mesh (tree_reader's promise: a tree that loads
// "answers exactly like a fresh build"), ray by ray and point by point.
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
