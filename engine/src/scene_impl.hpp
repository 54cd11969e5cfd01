#pragma once
// The internal interface behind mq::Scene: one implementation per structure (and per BVH width).
// Single queries are virtual (one indirect call per query is noise next to a traversal); batch queries are
// virtual too so each structure can run its own SIMD/packet kernels over a whole span.
#include <memory>
#include <span>
#include <vector>

#include "meshquery/scene.hpp"

namespace mq::detail {

class SceneImpl {
 public:
  explicit SceneImpl(Mesh mesh) : mesh_(std::move(mesh)) {}
  virtual ~SceneImpl() = default;
  SceneImpl(const SceneImpl&) = delete;
  SceneImpl& operator=(const SceneImpl&) = delete;

  const Mesh& mesh() const { return mesh_; }
  virtual Structure structure() const = 0;
  virtual int width() const { return 1; }
  virtual SceneStats stats() const = 0;

  virtual Hit intersect(const Ray& ray) const = 0;
  virtual bool occluded(const Ray& ray) const = 0;
  /// Default: a parallel loop of single-ray queries. Preconditions checked by Scene.
  virtual void intersect(std::span<const Ray> rays, std::span<Hit> hits, const QueryOptions& options) const;
  virtual void occluded(std::span<const Ray> rays, std::span<std::uint8_t> out, const QueryOptions& options) const;

  /// Precondition (checked by Scene): p finite, max_dist >= 0.
  virtual ClosestPoint closest_point(Vec3 p, float max_dist) const = 0;
  /// Default: a parallel loop of single closest-point queries. Precondition: max_dist >= 0; points may be
  /// non-finite (their result is "not found").
  virtual void closest_points(std::span<const Vec3> points, std::span<ClosestPoint> out, float max_dist,
                              const QueryOptions& options) const;
  /// Appends the ids of all triangles within `radius` of p (any order; Scene sorts).
  virtual void triangles_within(Vec3 p, float radius, std::vector<std::uint32_t>& out) const = 0;
  /// |generalized winding number| > 1/2. Default (query/inside.cpp): the exact O(N) sum. Precondition: p finite.
  virtual bool contains(Vec3 p) const;

 private:
  Mesh mesh_;
};

// Factories, one per structure (each defined next to its structure).
std::shared_ptr<const SceneImpl> make_naive_scene(Mesh mesh, const BuildOptions& options);   // accel/
std::shared_ptr<const SceneImpl> make_bbox_scene(Mesh mesh, const BuildOptions& options);    // accel/
std::shared_ptr<const SceneImpl> make_bvh_scene(Mesh mesh, const BuildOptions& options);     // bvh/
std::shared_ptr<const SceneImpl> make_kdtree_scene(Mesh mesh, const BuildOptions& options);  // kdtree/

}  // namespace mq::detail
