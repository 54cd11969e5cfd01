#pragma once
// The W-wide BVH scene. Its arrays are views, owned either by the builder's vectors or by a mapped tree file, so a
// loaded tree is used in place. Member functions are defined by concept, one file each:
//   build/        BvhScene::build (binned SAH, collapse to W-wide, triangle blocks)
//   bvh/          stats, scalar reference traversal (the oracle for the SIMD kernels)
//   query/        ray kernels (single, packet, batch), closest point, overlap
// Each .cpp explicitly instantiates the members it defines for W = 4 and W = 8
// (e.g. `template Hit BvhScene<4>::intersect(const Ray&) const;`).
#include <memory>
#include <mutex>
#include <span>

#include "bvh/triangle_block.hpp"
#include "bvh/wide_node.hpp"
#include "scene_impl.hpp"

namespace mq::detail {

struct WindingMoments;  // query/winding_number_moments.hpp
template <int W>
struct ClosestFrames;  // query/closest_frames.hpp

template <int W>
struct BvhArrays {
  std::span<const WideNode<W>> nodes;         ///< nodes[0] is the root; empty when no finite triangle exists
  std::span<const TriangleBlock<W>> blocks;   ///< leaf triangle blocks in leaf order
  std::shared_ptr<const void> owner;          ///< keeps nodes and blocks alive
  BuildOptions options;                       ///< the settings the tree was built with
  double build_seconds = 0.0;
};

template <int W>
class BvhScene final : public SceneImpl {
 public:
  static_assert(W == 4 || W == 8);

  BvhScene(Mesh mesh, BvhArrays<W> arrays) : SceneImpl(std::move(mesh)), arrays_(std::move(arrays)) {}

  /// Builds the tree (build/). Throws mq::Error on invalid options.
  static std::shared_ptr<const BvhScene> build(Mesh mesh, const BuildOptions& options);

  const BvhArrays<W>& arrays() const { return arrays_; }

  Structure structure() const override { return Structure::bvh; }
  int width() const override { return W; }
  SceneStats stats() const override;

  Hit intersect(const Ray& ray) const override;
  bool occluded(const Ray& ray) const override;
  void intersect(std::span<const Ray> rays, std::span<Hit> hits, const QueryOptions& options) const override;
  void occluded(std::span<const Ray> rays, std::span<std::uint8_t> out, const QueryOptions& options) const override;

  ClosestPoint closest_point(Vec3 p, float max_dist) const override;
  /// Points in Morton order, each query seeded with the previous one's winner; answers equal closest_point's.
  void closest_points(std::span<const Vec3> points, std::span<ClosestPoint> out, float max_dist,
                      const QueryOptions& options) const override;
  void triangles_within(Vec3 p, float radius, std::vector<std::uint32_t>& out) const override;
  /// Hierarchical winding number with a rigorous error bound (query/winding_number_tree.hpp).
  bool contains(Vec3 p) const override;
  /// Per-slot far-field moments for contains(), computed on first use (thread-safe; also for loaded trees).
  const WindingMoments& winding_moments() const;
  /// Oriented bounds of every child slot for closest-point culling (query/closest_frames.hpp), computed on first use
  /// (thread-safe; also for loaded trees); null when memory ran out then (queries cull on the boxes alone).
  const ClosestFrames<W>* closest_frames() const;

  /// Scalar reference traversal (plain C++, no SIMD): the oracle the SIMD kernels are tested against.
  Hit intersect_reference(const Ray& ray) const;
  bool occluded_reference(const Ray& ray) const;

 private:
  BvhArrays<W> arrays_;
  mutable std::once_flag moments_once_;
  mutable std::shared_ptr<const WindingMoments> moments_;
  mutable std::once_flag frames_once_;
  mutable std::shared_ptr<const ClosestFrames<W>> frames_;
};


}  // namespace mq::detail
