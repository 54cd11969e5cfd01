#pragma once
/// \file io.hpp
/// Tree files (prebuilt scenes, memory-mappable, validated on load; format in docs/tree_format.md) and mesh import.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "meshquery/scene.hpp"

namespace mq {

/// How load_scene obtains the file's bytes. Both validate the file identically before returning.
enum class LoadMode : std::uint8_t {
  mmap,    ///< map the file read-only and use it in place (zero-copy); the mapping lives as long as the Scene,
           ///< so the file must not be truncated or rewritten in place meanwhile (deleting or renaming over it is fine)
  memory,  ///< read the file into one owned, 64-byte aligned buffer; the Scene does not depend on the file afterwards
};

/// The current tree-file format version; load_scene rejects every other version with a message.
inline constexpr std::uint32_t tree_format_version = 1;

/// What a tree file's header says, as read_tree_info reports it (the header is validated, the sections are not).
struct TreeFileInfo {
  std::uint32_t version = 0;
  Structure structure = Structure::naive;
  int width = 1;                    ///< BVH node width (4 or 8), 1 for the other structures
  std::uint64_t triangles = 0;
  std::uint64_t vertices = 0;
  std::uint64_t nodes = 0;          ///< BVH nodes (0 for naive/bbox)
  std::uint64_t blocks = 0;         ///< BVH leaf triangle blocks
  std::uint64_t file_bytes = 0;
  std::uint64_t triangle_hash = 0;  ///< triangle_hash() of the source mesh
  BuildOptions options;             ///< the settings the tree was built with (threads is not stored: 0)
  double build_seconds = 0.0;
};

/// Writes `scene` (any structure; naive/bbox store only the mesh) to `path` atomically: the bytes go to a temporary
/// file in the same directory that is renamed over `path` only once complete, so no partial file ever carries the
/// name. Throws mq::Error (naming the file) on I/O failure.
void save_scene(const Scene& scene, const std::string& path);

/// The tree-file bytes save_scene would write (for tests, fuzzing and custom storage).
std::vector<std::byte> serialize_scene(const Scene& scene);

/// How much load_scene proves about a tree file before returning it (docs/tree_format.md, "What loading checks").
enum class Validation : std::uint8_t {
  /// The default. The header, the section table and every section's XXH3-64 checksum, every mesh index < vertex
  /// count, and the tree's structure: every child index in range, each node reached exactly once from the root,
  /// depth bounded, empty lanes with the inverted box and used lanes with lo <= hi (no NaN), every leaf range inside
  /// the block array and each block in exactly one leaf, every block lane padding or a prim id < triangle count
  /// whose stored corners are finite (KD-tree: child indices, leaf ranges, prim ids, depth, finite root box).
  /// Guarantees: any accidental damage (truncation, flipped bits, a wrong version, another file renamed) is an
  /// error, and no input whatsoever can make a query crash, read out of bounds or fail to terminate. Does not prove
  /// that the tree answers like a fresh build: a deliberately crafted file with recomputed checksums can load and
  /// then give wrong answers. Costs about one pass over the file at memory speed.
  integrity,
  /// Everything `integrity` checks, plus the semantic proof that the tree answers exactly like a fresh build over
  /// the stored mesh: every stored triangle bitwise equal to the mesh triangle its prim id names, each prim at most
  /// once, exactly the finite triangles present, every box containing its triangles (KD-tree: the partition is
  /// replayed). For files from untrusted sources; several times the cost of `integrity`.
  full,
};

/// How load_scene reads and checks a tree file.
struct LoadOptions {
  LoadMode mode = LoadMode::mmap;                 ///< ignored by load_scene_from_memory
  Validation validation = Validation::integrity;  ///< what is proven before the Scene is returned
  int threads = 0;  ///< 0 = all hardware threads; the result and the error message are the same for every count
};

/// Loads a tree file written by save_scene, validated as options.validation says (the header, the section bounds
/// against the file size and every checksum at either level). Any failure throws mq::Error naming the file and
/// what/where, and nothing is left half-built. The Scene shares ownership of the mapping or buffer. The threads
/// run the checksums and the checks side by side (small files use one).
Scene load_scene(const std::string& path, const LoadOptions& options);

/// load_scene(path, {mode, Validation::integrity, threads}).
Scene load_scene(const std::string& path, LoadMode mode = LoadMode::mmap, int threads = 0);

/// Like load_scene, from bytes in memory (copied into an aligned buffer first; options.mode is ignored). `name`
/// prefixes error messages.
Scene load_scene_from_memory(std::span<const std::byte> bytes, const std::string& name, const LoadOptions& options);

/// load_scene_from_memory(bytes, name, {.validation = Validation::integrity, .threads = threads}).
Scene load_scene_from_memory(std::span<const std::byte> bytes, const std::string& name = "<memory>",
                             int threads = 0);

/// "integrity" or "full".
const char* to_string(Validation v);

/// The validated header of a tree file (sections are not read). Throws mq::Error like load_scene.
TreeFileInfo read_tree_info(const std::string& path);

/// True when `path` is a readable file that starts with the tree-file magic (says nothing about its validity).
bool is_tree_file(const std::string& path);

/// XXH3-64 of the triangles' corner coordinates in primitive order (9 float32 each, little-endian): identifies the
/// source geometry independently of vertex sharing. Stored in tree files.
std::uint64_t triangle_hash(const Mesh& mesh);

/// Writes `bytes` to `path` atomically (temporary file in the same directory, then rename). Throws mq::Error.
void write_file_atomically(const std::string& path, std::span<const std::byte> bytes);

/// Imports a triangle mesh (OFF, OBJ, PLY, STL, glTF/GLB and whatever else Assimp reads). Primitive ids are the
/// triangles in file order: polygons fan-triangulated from their first vertex, several meshes concatenated in the
/// file's mesh order (each placed by the first scene node that references it), degenerate triangles kept; point
/// and line primitives are skipped. Throws mq::Error naming the file on a missing, unreadable, unparsable or
/// triangle-less file.
/// Defined in the separate library meshquery::import (it links Assimp; installed, and found by
/// find_package(meshquery) when Assimp is installed): link that target to use it.
Mesh import_mesh(const std::string& path);

}  // namespace mq
