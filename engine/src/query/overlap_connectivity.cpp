#include "query/overlap_connectivity.hpp"

#include "math/predicates.hpp"
#include "meshquery/geometry.hpp"

namespace mq::detail {

namespace {

/// Exactly collinear corners (zero area): every axis projection is degenerate.
bool collinear(Vec3 a, Vec3 b, Vec3 c) {
  for (int drop = 0; drop < 3; ++drop)
    if (orient2d(project(a, drop), project(b, drop), project(c, drop)) != 0) return false;
  return true;
}

bool point_in_triangle(Vec3 p, Vec3 a, Vec3 b, Vec3 c) { return segment_intersects_triangle(p, p, a, b, c); }

}  // namespace

int shared_corners(const Mesh& mesh, std::uint32_t a, std::uint32_t b) {
  const auto idx = mesh.indices();
  int n = 0;
  for (int i = 0; i < 3; ++i) {
    const std::uint32_t v = idx[3 * a + i];
    bool repeated = false;  // a triangle listing one index twice counts it once
    for (int k = 0; k < i; ++k) repeated = repeated || idx[3 * a + k] == v;
    if (!repeated && (v == idx[3 * b] || v == idx[3 * b + 1] || v == idx[3 * b + 2])) ++n;
  }
  return n;
}

bool meets_beyond_shared(const Mesh& mesh, std::uint32_t a, std::uint32_t b) {
  const auto idx = mesh.indices();
  const std::uint32_t ia[3] = {idx[3 * a], idx[3 * a + 1], idx[3 * a + 2]};
  const std::uint32_t ib[3] = {idx[3 * b], idx[3 * b + 1], idx[3 * b + 2]};
  int in_b[3];  // where corner i of a appears in b, or -1
  int shared = 0;
  for (int i = 0; i < 3; ++i) {
    in_b[i] = -1;
    for (int j = 0; j < 3; ++j)
      if (ia[i] == ib[j]) in_b[i] = j;
    shared += in_b[i] >= 0 ? 1 : 0;
  }
  const Triangle ta = mesh.triangle(a), tb = mesh.triangle(b);
  if (shared == 0) return triangles_intersect(ta.v0, ta.v1, ta.v2, tb.v0, tb.v1, tb.v2);
  if (shared == 3) return true;
  // Repeated indices within a triangle, or zero-area triangles: the rules below assume proper triangles.
  if (ia[0] == ia[1] || ia[1] == ia[2] || ia[0] == ia[2] || ib[0] == ib[1] || ib[1] == ib[2] || ib[0] == ib[2] ||
      collinear(ta.v0, ta.v1, ta.v2) || collinear(tb.v0, tb.v1, tb.v2))
    return true;
  const Vec3 A[3] = {ta.v0, ta.v1, ta.v2}, B[3] = {tb.v0, tb.v1, tb.v2};
  if (shared == 1) {
    int sa = 0;
    while (in_b[sa] < 0) ++sa;
    const int sb = in_b[sa];
    // The contact, a convex set containing the shared vertex s, is more than s iff its far end (on an edge
    // opposite s) differs from s: test both opposite edges against the other triangle.
    return segment_intersects_triangle(A[(sa + 1) % 3], A[(sa + 2) % 3], B[0], B[1], B[2]) ||
           segment_intersects_triangle(B[(sb + 1) % 3], B[(sb + 2) % 3], A[0], A[1], A[2]);
  }
  // One shared edge uv, opposite corners wa (of a) and wb (of b).
  int wa = 0;
  while (in_b[wa] >= 0) ++wa;
  const int wb = 3 - in_b[(wa + 1) % 3] - in_b[(wa + 2) % 3];
  const Vec3 u = A[(wa + 1) % 3], v = A[(wa + 2) % 3];
  return point_in_triangle(A[wa], B[0], B[1], B[2]) || point_in_triangle(B[wb], A[0], A[1], A[2]) ||
         segments_intersect(u, A[wa], v, B[wb]) || segments_intersect(v, A[wa], u, B[wb]);
}

}  // namespace mq::detail
