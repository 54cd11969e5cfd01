#pragma once
/// \file build.hpp
/// How a Scene's acceleration structure is built, and the statistics every structure reports.
#include <cstdint>
#include <string>
#include <vector>

namespace mq {

/// The acceleration structures. All answer the same queries with the same answers.
enum class Structure : std::uint8_t {
  naive = 0,   ///< every triangle, O(N) per query: the test oracle
  bbox = 1,    ///< reject queries that miss the scene's bounding box, then every triangle
  bvh = 2,     ///< binned-SAH BVH collapsed to 4- or 8-wide SIMD nodes
  kdtree = 3,  ///< SAH KD-tree with bounded triangle duplication
};

/// "naive", "bbox", "bvh", "kdtree".
const char* to_string(Structure s);
/// Parses a structure name; throws mq::Error naming the valid choices.
Structure parse_structure(const std::string& name);

/// How a BVH is built (other structures ignore it).
enum class BuildQuality : std::uint8_t {
  standard = 0,  ///< binned SAH (the default): the fastest trees to trace
  fast = 1,      ///< Morton order: centroids sorted along a Z-order curve, split at the highest differing bit
                 ///< (Lauterbach et al. 2009, "Fast BVH Construction on GPUs"). Several times quicker to build;
                 ///< the trees trace rays slower, and suit queries run once per build (e.g. collide after a move)
};

/// "standard", "fast".
const char* to_string(BuildQuality q);
/// Parses a quality name; throws mq::Error naming the valid choices.
BuildQuality parse_build_quality(const std::string& name);

/// Build settings. Defaults are the tuned ones; validate() rejects out-of-range values with an mq::Error.
struct BuildOptions {
  Structure structure = Structure::bvh;
  int width = 8;              ///< BVH node width and leaf triangle-block width: 4 or 8
  int max_leaf_size = 16;     ///< most triangles in one leaf, 1..64 (the KD-tree may exceed it only when splitting cannot help)
  int bins = 16;              ///< SAH buckets per axis, 2..32 (ranges of 16K+ triangles bin a fixed 8K..16K sample)
  int threads = 0;            ///< 0: all hardware threads; the tree is bitwise identical for any count
  float traversal_cost = 1.0f;     ///< SAH cost of visiting a node, relative to...
  float intersection_cost = 1.0f;  ///< ...the cost of intersecting up to 8 triangles of a leaf (any width)
  BuildQuality quality = BuildQuality::standard;  ///< BVH only; fast builds ignore bins and the two costs

  /// Throws mq::Error when a field is out of range.
  void validate() const;
};

/// Statistics of a built structure (naive and bbox report zero nodes).
struct SceneStats {
  Structure structure = Structure::naive;
  int width = 1;
  std::uint64_t triangles = 0;          ///< triangles in the mesh
  std::uint64_t referenced_triangles = 0;  ///< triangle references in leaves (> triangles for a KD-tree)
  std::uint64_t nodes = 0;              ///< inner nodes
  std::uint64_t leaves = 0;
  int depth = 0;                        ///< longest root-to-leaf path in nodes
  std::vector<std::uint64_t> leaf_size_histogram;  ///< [k] = number of leaves holding k triangles
  double sah_cost = 0.0;
  std::uint64_t bytes = 0;              ///< structure plus leaf triangle storage, excluding the source mesh
  double bytes_per_triangle = 0.0;
  double build_seconds = 0.0;
};

}  // namespace mq
