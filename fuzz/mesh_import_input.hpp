#pragma once
// The mesh_import fuzzer's input format, shared with its replay test (tests/test_fuzz_replay.cpp): byte 0 picks the
// file extension (byte % 6: 0 off, 1 obj, 2 ply, 3 stl, 4 gltf, 5 glb), the remaining bytes are the file.
#include <cstddef>
#include <cstdint>

#include "meshquery/mesh.hpp"

namespace mq_fuzz {

inline const char* import_extension(std::uint8_t selector) {
  static const char* const extensions[] = {".off", ".obj", ".ply", ".stl", ".gltf", ".glb"};
  return extensions[selector % 6];
}

/// What import_mesh promises for any file it accepts: at least one triangle, every index in range.
inline bool valid_import(const mq::Mesh& mesh) {
  if (mesh.triangle_count() == 0 || mesh.indices().size() != 3 * mesh.triangle_count()) return false;
  for (std::uint32_t i : mesh.indices())
    if (i >= mesh.vertex_count()) return false;
  return true;
}

}  // namespace mq_fuzz
