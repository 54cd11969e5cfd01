#pragma once
// The KD-tree scene (seed 4 of the acceleration-structures issue). Its arrays are views, owned either by the
// builder's vectors or by a mapped tree file, so a loaded tree is used in place. Member functions by concept:
//   kdtree/kd_builder.cpp    building (SAH over clipped triangle bounds, duplication budget)
//   kdtree/kd_traversal.cpp  ray queries (front-to-back, t-interval stack)
//   kdtree/kd_closest.cpp    closest point and triangles_within (nearest-first, shrinking radius)
//   kdtree/kdtree_scene.cpp  stats and the factory
#include <cstdint>
#include <memory>
#include <span>

#include "kdtree/kd_node.hpp"
#include "scene_impl.hpp"

namespace mq::detail {

/// Traversal stacks hold this many entries: a tree may be at most this deep (the builder stays <= 60; a tree-file
/// loader must reject deeper trees).
inline constexpr int kd_stack_size = 64;

struct KdTreeArrays {
  std::span<const KdNode> nodes;                ///< nodes[0] is the root; empty when no finite triangle exists
  std::span<const std::uint32_t> prim_indices;  ///< leaf triangle ids, leaf after leaf (a triangle may repeat)
  Aabb bounds;                                  ///< the root box: bounds of all finite triangles
  std::shared_ptr<const void> owner;            ///< keeps nodes and prim_indices alive
  BuildOptions options;                         ///< the settings the tree was built with
  double build_seconds = 0.0;
};

class KdTreeScene final : public SceneImpl {
 public:
  /// Wraps already-built arrays (from the builder or a tree file) after checking them against `mesh`: every child
  /// index points forward and in range, every leaf range lies in prim_indices, every prim id is a finite triangle
  /// of the mesh, the depth is at most kd_stack_size - 1 and the bounds are finite. Throws mq::Error naming the
  /// first problem (so a corrupt tree file can never make a query read out of bounds).
  KdTreeScene(Mesh mesh, KdTreeArrays arrays);

  /// Builds the tree (kd_builder.cpp). Throws mq::Error on invalid options.
  static std::shared_ptr<const KdTreeScene> build(Mesh mesh, const BuildOptions& options);

  const KdTreeArrays& arrays() const { return arrays_; }

  Structure structure() const override { return Structure::kdtree; }
  SceneStats stats() const override;

  Hit intersect(const Ray& ray) const override;
  bool occluded(const Ray& ray) const override;
  ClosestPoint closest_point(Vec3 p, float max_dist) const override;
  void triangles_within(Vec3 p, float radius, std::vector<std::uint32_t>& out) const override;

 private:
  KdTreeArrays arrays_;
};

}  // namespace mq::detail
