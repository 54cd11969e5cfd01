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

/// How load_scene obtains the file's bytes. Both validate the whole file identically before returning.
enum class LoadMode : std::uint8_t {
  mmap,    ///< map the file read-only and use it in place (zero-copy); the mapping lives as long as the Scene
  memory,  ///< read the file into one owned, 64-byte aligned buffer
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

/// Loads a tree file written by save_scene. Before returning it checks the magic, version, endianness, layout,
/// every section's bounds against the file size, every checksum (XXH3-64), every index, child reference, leaf
/// range, prim id and bound; any damage throws mq::Error naming the file and what/where, and nothing is left
/// half-built. The Scene shares ownership of the mapping or buffer. `threads` (0 = all hardware threads) run the
/// checksums and the structural checks side by side; the result, and the error for a damaged file, are the same
/// for every count.
Scene load_scene(const std::string& path, LoadMode mode = LoadMode::mmap, int threads = 0);

/// Like load_scene, from bytes in memory (copied into an aligned buffer first). `name` prefixes error messages.
Scene load_scene_from_memory(std::span<const std::byte> bytes, const std::string& name = "<memory>",
                             int threads = 0);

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
