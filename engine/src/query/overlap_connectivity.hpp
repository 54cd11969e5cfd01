#pragma once
// Self-intersection filter: whether two intersecting triangles of one mesh that share vertices (by index) meet
// anywhere other than their shared vertex or edge.
#include <cstdint>
#include <span>
#include <vector>

#include "meshquery/mesh.hpp"

namespace mq::detail {

/// Precondition: triangles a != b of `mesh` intersect (always true when they share a vertex index). Returns false when their only contact
/// may be the vertex or edge they share in the connectivity (same vertex indices), true otherwise:
///  - no shared index: triangles_intersect (touching counts);
///  - one shared vertex s: true iff the edge of a opposite s meets triangle b, or the edge of b opposite s meets a
///    (for non-degenerate triangles this is exactly "they meet somewhere other than s": the far end of the
///    intersection segment, which starts at s, lies on an opposite edge);
///  - one shared edge uv (opposite corners w_a, w_b): true iff w_a lies in b, w_b in a, or edge u w_a meets edge
///    v w_b or edge v w_a meets edge u w_b (they overlap beyond uv only when folded onto each other, coplanar:
///    non-coplanar pairs are rejected first with one orientation test);
///  - three shared indices (a repeated face): true.
/// All sub-tests are exact (geometry.hpp: segment_intersects_triangle, segments_intersect on exact orientation
/// predicates), so the answer is exact for proper triangles. Conservative cases: a triangle with exactly collinear
/// corners or a repeated index that shares a vertex is reported (true).
/// `degenerate` is degenerate_triangles(mesh).
bool meets_beyond_shared(const Mesh& mesh, std::span<const std::uint8_t> degenerate, std::uint32_t a, std::uint32_t b);

/// Per triangle: 1 when its corners are exactly collinear (zero area) or it lists an index twice, else 0.
std::vector<std::uint8_t> degenerate_triangles(const Mesh& mesh);

}  // namespace mq::detail
