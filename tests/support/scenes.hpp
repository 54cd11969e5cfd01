#pragma once
// Scene, ray and point generators for tests. Deterministic for a given seed (splitmix64 with our own uniform
// mapping, so results do not depend on the standard library's distributions).
#include <cstdint>
#include <string>
#include <vector>

#include "meshquery/meshquery.hpp"

namespace mq::test {

/// A small deterministic random generator: uniform floats and integers independent of the standard library.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull) {}
  std::uint64_t next_u64();
  /// Uniform in [0, 1).
  double uniform();
  /// Uniform in [lo, hi).
  float uniform(float lo, float hi) { return lo + static_cast<float>(uniform()) * (hi - lo); }
  /// Uniform integer in [0, n). Precondition: n > 0.
  std::uint64_t below(std::uint64_t n) { return next_u64() % n; }
  /// Uniform point in the box.
  Vec3 point_in(const Aabb& box);
  /// Uniform direction on the unit sphere.
  Vec3 direction();

 private:
  std::uint64_t state_;
};

/// `n` random triangles inside the box [offset, offset + scale]^3, each about `size` * scale across.
Mesh random_soup(std::uint64_t seed, std::size_t n, float scale = 1.0f, Vec3 offset = {}, float size = 0.1f);

/// A closed, indexed (shared vertices) UV sphere: `rings` bands of `segments` quads split into triangles, fans at
/// the poles; each vertex pushed radially by up to `perturb` * radius (deterministic from seed). Watertightness
/// tests use it.
Mesh sphere(int rings, int segments, float radius = 1.0f, Vec3 center = {}, float perturb = 0.0f,
            std::uint64_t seed = 1);

/// A flat nx x ny grid of quads (2 triangles each) in the z = offset.z plane spanning [0, scale]^2 + offset; indexed.
Mesh grid(int nx, int ny, float scale = 1.0f, Vec3 offset = {});

/// `n` copies of one triangle (all centroids identical).
Mesh duplicates(std::size_t n);

/// `n` random needle-like sliver triangles (one very short height); every third one exactly collinear.
Mesh slivers(std::uint64_t seed, std::size_t n);

/// Every triangle midpoint-subdivided into 4, `levels` times (each triangle -> 4^levels, in order). Returns a soup.
Mesh subdivide(const Mesh& mesh, int levels);

/// The box of the finite triangles of `mesh` (an empty box when there is none).
Aabb bounds(const Mesh& mesh);

/// `n` rays with origins uniform in `box` (grown by 10%) and uniform unit directions, tmin 0, tmax inf.
std::vector<Ray> random_rays(std::uint64_t seed, std::size_t n, const Aabb& box);

/// Pinhole camera rays (width x height, row-major) looking at the box centre from outside, seeing the whole box.
std::vector<Ray> camera_rays(const Aabb& box, int width, int height);

/// `n` points uniform in `box` grown by `margin` times its extent on each side.
std::vector<Vec3> random_points(std::uint64_t seed, std::size_t n, const Aabb& box, float margin = 0.25f);

/// A named test scene.
struct NamedMesh {
  std::string name;
  Mesh mesh;
};

/// The standard cross-structure test set (>= 20 meshes): 0, 1, 3 and 7 triangles, random soups of many sizes,
/// scales 1e-3..1e6, an offset of 1e5, closed spheres (one perturbed, far from the origin), a coplanar grid,
/// identical centroids, slivers, NaN/inf and 1e30 vertices. `large` adds 100k duplicates (instead of 2k), a 100k
/// soup and a 100k sphere.
std::vector<NamedMesh> standard_meshes(bool large = false);

}  // namespace mq::test
