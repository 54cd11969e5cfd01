#pragma once
// Our own PLY reader. Assimp 5.2's PLY loader never returns on some malformed headers (a cut-short "end_header"
// line) and leaks when it throws on a bad vertex line (inputs in tests/fuzz_regressions/mesh_import/), so the CLI
// must not hand PLY files to it.
#include <string>
#include <string_view>

#include "meshquery/mesh.hpp"

namespace mq::detail {

/// Parses a PLY file (ascii, binary_little_endian or binary_big_endian, version 1.0; header in ply_header.hpp):
/// the "vertex" element's x, y, z properties (any numeric type; doubles beyond the float range become +-inf, so
/// their triangles are skipped by every query) and the "face" element's "vertex_indices" (or "vertex_index") list
/// (any integer count and item types). Every other element and property is skipped. Faces are fanned from their
/// first corner in file order; faces with fewer than 3 corners are skipped. Every element count is checked against
/// the bytes left in the file before anything is allocated or read. Throws mq::Error "<name>: line L: ..." (ascii)
/// or "<name>: byte B: ..." (binary), naming the element, row and property, on anything malformed: bad header,
/// short file, bad number, a negative or out-of-range vertex index, counts larger than the file could hold.
Mesh parse_ply(std::string_view bytes, const std::string& name);

}  // namespace mq::detail
