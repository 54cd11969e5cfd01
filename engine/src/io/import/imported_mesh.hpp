#pragma once
// The last step every importer shares: the positions and fanned indices read from a file become a Mesh.
#include <cstdint>
#include <span>
#include <string>

#include "meshquery/mesh.hpp"

namespace mq::detail {

/// The Mesh of `positions` and `indices` (3 per triangle) read from file `name`. Throws mq::Error "<name>: ..." when
/// there is no triangle at all, or when Mesh::from_indexed rejects the data (e.g. more than 2^32-1 triangles).
inline Mesh imported_mesh(std::span<const Vec3> positions, std::span<const std::uint32_t> indices,
                          const std::string& name) {
  if (indices.empty()) throw Error(name + ": the file contains no triangles");
  try {
    return Mesh::from_indexed(positions, indices);
  } catch (const Error& e) {
    throw Error(name + ": " + e.what());
  }
}

}  // namespace mq::detail
