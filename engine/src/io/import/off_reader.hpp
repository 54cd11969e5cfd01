#pragma once
// Our own OFF reader. Assimp 5.2's OFF loader silently clamps out-of-range vertex indices to the last vertex and
// drops faces with more than 9 corners, which would break "never drop a triangle, reject bad indices".
#include <string>
#include <string_view>

#include "meshquery/mesh.hpp"

namespace mq::detail {

/// Parses ASCII OFF (also COFF/NOFF/STOFF-style extra per-vertex columns and per-face colours, which are ignored):
/// an optional header line, "nv nf ne", nv vertex lines, nf face lines "n i0 .. i(n-1)". '#' starts a comment.
/// Faces are fanned from their first corner; faces with fewer than 3 corners are skipped. Throws mq::Error
/// "<name>: line L: ..." on anything malformed (bad counts, short files, bad numbers, indices out of range).
Mesh parse_off(std::string_view text, const std::string& name);

}  // namespace mq::detail
