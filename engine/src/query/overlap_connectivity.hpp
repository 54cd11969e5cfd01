#pragma once
// Self-intersection filter: whether two intersecting triangles of one mesh that share vertices (by index) meet
// anywhere other than their shared vertex or edge.
#include <cstdint>

#include "meshquery/mesh.hpp"

namespace mq::detail {

/// Number of distinct vertex indices triangles a and b of `mesh` have in common (0..3).
int shared_corners(const Mesh& mesh, std::uint32_t a, std::uint32_t b);

/// Precondition: triangles a != b of `mesh` intersect (always true when they share a vertex index). Returns false when their only contact
/// may be the vertex or edge they share in the connectivity (same vertex indices), true otherwise:
///  - no shared index: triangles_intersect (touching counts);
///  - one shared vertex s: true iff the edge of a opposite s meets triangle b, or the edge of b opposite s meets a
///    (for non-degenerate triangles this is exactly "they meet somewhere other than s": the far end of the
///    intersection segment, which starts at s, lies on an opposite edge);
///  - one shared edge uv (opposite corners w_a, w_b): true iff w_a lies in b, w_b in a, or edge u w_a meets edge
///    v w_b or edge v w_a meets edge u w_b (they overlap beyond uv only when folded onto each other, coplanar);
///  - three shared indices (a repeated face): true.
/// All sub-tests are exact (geometry.hpp: segment_intersects_triangle, segments_intersect on exact orientation
/// predicates), so the answer is exact for proper triangles. Conservative cases: a triangle with exactly collinear
/// corners or a repeated index that shares a vertex is reported (true).
bool meets_beyond_shared(const Mesh& mesh, std::uint32_t a, std::uint32_t b);

}  // namespace mq::detail
