#pragma once
// Bench meshes: plain indexed triangle arrays, generated in code or read from the CGAL sample meshes, refined by
// midpoint subdivision, and a cache so each scene is loaded or generated once per run.
#include <cstdint>
#include <string>
#include <vector>

#include "meshquery/types.hpp"

namespace mqb {

/// An indexed triangle mesh as the bench holds it (3 indices per triangle).
struct BenchMesh {
  std::string name;
  std::vector<mq::Vec3> positions;
  std::vector<std::uint32_t> indices;

  std::size_t triangle_count() const { return indices.size() / 3; }
  mq::Aabb bounds() const;
};

/// Reads an ASCII OFF file (polygons fan-triangulated from their first vertex). Throws std::runtime_error naming
/// the file and line on malformed input.
BenchMesh read_off(const std::string& path);

/// One level of midpoint subdivision: every triangle becomes 4, edge midpoints shared (a closed mesh stays closed).
BenchMesh subdivide_midpoint(const BenchMesh& mesh);

/// A closed icosphere of radius 1 subdivided `levels` times (20 * 4^levels triangles), radially perturbed by a
/// deterministic pseudo-random amount up to `bumpiness`.
BenchMesh make_icosphere(int levels, float bumpiness);

/// Scales `mesh` uniformly so its bounding box's longest side is `size`, centred at `center`.
BenchMesh normalized(const BenchMesh& mesh, mq::Vec3 center, float size);

/// Concatenates meshes into one (prim ids: the parts' triangles in order).
BenchMesh concatenate(const std::vector<BenchMesh>& parts, const std::string& name);

/// Applies an affine transform to every vertex.
BenchMesh transformed(const BenchMesh& mesh, const mq::Transform& t, const std::string& name);

/// The directory that holds the extracted CGAL sample meshes; extracts `names` (e.g. "armadillo") from Debian's
/// libcgal-dev/libcgal-demo data.tar.gz on first use. Returns "" (with a notice on stderr) when unavailable.
std::string cgal_mesh_path(const std::string& name);

/// Named bench scenes, loaded or generated once and cached:
///   "sphere20k"     generated icosphere, 20480 triangles
///   "<mesh>"        a CGAL sample mesh (armadillo, bunny00, ...)
///   "<mesh>_s<k>"   that mesh midpoint-subdivided k times (armadillo_s2: 832K, armadillo_s4: 13.3M)
///   "overlap"       six sample meshes, normalized and placed overlapping, in one mesh
/// Throws std::runtime_error when a needed file is unavailable.
const BenchMesh& bench_mesh(const std::string& name);

/// True when `bench_mesh(name)` can be produced on this machine (data files present or extractable).
bool bench_mesh_available(const std::string& name);

}  // namespace mqb
