#pragma once
/// \file scene.hpp
/// mq::Scene: a mesh plus an acceleration structure, answering ray, closest-point and overlap queries. A built
/// scene is immutable: any number of threads may query one scene at once.
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "meshquery/build.hpp"
#include "meshquery/mesh.hpp"
#include "meshquery/types.hpp"

namespace mq {

namespace detail {
class SceneImpl;
}

/// Which ray kernel a batch query uses.
enum class Kernel : std::uint8_t { automatic, single, packet8, packet16 };
/// "auto", "single", "packet8", "packet16".
const char* to_string(Kernel k);
/// Parses a kernel name; throws mq::Error naming the valid choices.
Kernel parse_kernel(const std::string& name);

/// Options for batch queries.
struct QueryOptions {
  Kernel kernel = Kernel::automatic;  ///< ray batches only
  int threads = 0;                    ///< 0: all hardware threads; results do not depend on it
};

/// A triangle mesh and its acceleration structure. Copies are cheap and share the immutable structure.
class Scene {
 public:
  /// An empty scene (0 triangles): every query misses.
  Scene();
  /// Builds the structure for `mesh` (shared, not copied). Throws mq::Error on invalid options and when memory
  /// runs out (nothing leaks; the engine stays usable).
  static Scene build(Mesh mesh, const BuildOptions& options = {});

  const Mesh& mesh() const;
  Structure structure() const;
  /// Node width of a BVH (4 or 8), 1 for the other structures.
  int width() const;
  SceneStats stats() const;

  // ---- rays (see Ray and Hit for the exact semantics) ----
  /// Closest hit of `ray`, watertight: a ray through a shared edge or vertex of a closed mesh hits it.
  Hit intersect(const Ray& ray) const;
  /// True when `ray` hits any triangle within [tmin, tmax]; stops at the first hit found.
  bool occluded(const Ray& ray) const;
  /// Closest hits of many rays. Precondition: hits.size() == rays.size() (else mq::Error).
  void intersect(std::span<const Ray> rays, std::span<Hit> hits, const QueryOptions& options = {}) const;
  /// Occlusion of many rays: 1 = occluded, 0 = not. Precondition: occluded.size() == rays.size().
  void occluded(std::span<const Ray> rays, std::span<std::uint8_t> occluded, const QueryOptions& options = {}) const;

  // ---- closest points ----
  // A BVH scene's first closest-point query (closest_point, closest_points, triangles_within) computes oriented
  // bounds of every node's child slots, kept for the scene's later queries (thread-safe, once; built and loaded
  // trees alike): ~3.7 ms at 52K triangles and ~1 s at 13M on one core, ~14 bytes per triangle.
  /// The closest point on the mesh to `p` within distance `max_dist` (inclusive), else "not found".
  ClosestPoint closest_point(Vec3 p, float max_dist = inf) const;
  /// Closest points of many points. Precondition: out.size() == points.size().
  void closest_points(std::span<const Vec3> points, std::span<ClosestPoint> out, float max_dist = inf,
                      const QueryOptions& options = {}) const;
  /// Ids of all triangles within distance `radius` of `p` (inclusive), sorted ascending.
  std::vector<std::uint32_t> triangles_within(Vec3 p, float radius) const;
  /// Signed distance to a closed mesh: negative inside (see contains), positive outside,
  /// 0 on the surface; +inf when the scene has no finite triangle or p is not finite. Magnitude: closest_point.
  float signed_distance(Vec3 p) const;
  /// True when `p` is inside the closed mesh: |generalized winding number w(p)| > 1/2 (Jacobson et al. 2013;
  /// outward or inward orientation both work). Naive, bbox and KD-tree scenes sum over all triangles in double
  /// (O(triangles)). BVH scenes sum hierarchically (Barill et al. 2018): far clusters by a second-order
  /// expansion with a rigorous error bound, near ones exactly; the bound is refined until w is provably on one
  /// side of 1/2, else the full sum decides. So the answer equals the full sum's whenever that sum is farther
  /// than 1e-9 from 1/2 (on a closed mesh: everywhere off the surface); typically O(log triangles) per call.
  /// The first call on a BVH scene computes per-node moments (280 bytes per node slot: about 110 bytes per
  /// triangle for BVH8 on armadillo; O(triangles) time, 25 ms for armadillo's 52K triangles), kept with the scene.
  /// Open or non-manifold meshes get the winding-number answer (well defined, but "inside" is then a soft
  /// notion); points on the surface (or within rounding of it): either answer. Not finite p or empty mesh: false.
  bool contains(Vec3 p) const;

  /// Internal: the implementation (for the engine's own modules).
  const detail::SceneImpl& impl() const { return *impl_; }
  explicit Scene(std::shared_ptr<const detail::SceneImpl> impl);

 private:
  static Scene build_unchecked(Mesh mesh, const BuildOptions& options);
  std::shared_ptr<const detail::SceneImpl> impl_;
};

/// All intersecting triangle pairs (a from `a`, b from `b`), with `b_to_a` applied to b's vertices, sorted by
/// (a, b). Triangles that only touch count as intersecting (see geometry.hpp, triangles_intersect).
std::vector<PrimPair> collide(const Scene& a, const Scene& b, const Transform& b_to_a = {},
                              const QueryOptions& options = {});
/// True when any triangle of `a` intersects any triangle of `b` (after `b_to_a`); stops at the first pair.
bool intersects(const Scene& a, const Scene& b, const Transform& b_to_a = {});
/// Self-intersections of one mesh: intersecting pairs (a < b), excluding pairs whose only contact is a vertex or
/// edge they share in the connectivity. Sorted.
std::vector<PrimPair> self_intersections(const Scene& scene, const QueryOptions& options = {});

}  // namespace mq
