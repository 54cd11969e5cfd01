#include "query/overlap_connectivity.hpp"

#include "math/predicates.hpp"
#include "meshquery/geometry.hpp"

namespace mq::detail {

namespace {

/// Exactly collinear corners (zero area): every axis projection is degenerate. A double-precision cross product
/// (differences of floats are exact in double, products nearly so) settles every clearly non-degenerate
/// triangle; only the near-degenerate ones go to the exact predicates.
bool collinear(Vec3 a, Vec3 b, Vec3 c) {
  const double ux = double(b.x) - a.x, uy = double(b.y) - a.y, uz = double(b.z) - a.z;
  const double vx = double(c.x) - a.x, vy = double(c.y) - a.y, vz = double(c.z) - a.z;
  const double nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
  const double nn = nx * nx + ny * ny + nz * nz;
  if (nn > 1e-20 * (ux * ux + uy * uy + uz * uz) * (vx * vx + vy * vy + vz * vz)) return false;
  for (int drop = 0; drop < 3; ++drop)
    if (orient2d(project(a, drop), project(b, drop), project(c, drop)) != 0) return false;
  return true;
}

/// Closed boxes of a segment and a triangle overlap (a cheap, exact rejection before the exact tests).
bool boxes_overlap(Vec3 p, Vec3 q, Vec3 a, Vec3 b, Vec3 c) {
  Aabb s, t;
  s.grow(p), s.grow(q), t.grow(a), t.grow(b), t.grow(c);
  return s.lo.x <= t.hi.x && t.lo.x <= s.hi.x && s.lo.y <= t.hi.y && t.lo.y <= s.hi.y && s.lo.z <= t.hi.z &&
         t.lo.z <= s.hi.z;
}

bool segment_meets_triangle(Vec3 p, Vec3 q, Vec3 a, Vec3 b, Vec3 c) {
  return boxes_overlap(p, q, a, b, c) && segment_intersects_triangle(p, q, a, b, c);
}

bool point_in_triangle(Vec3 p, Vec3 a, Vec3 b, Vec3 c) { return segment_meets_triangle(p, p, a, b, c); }

bool segments_meet(Vec3 p, Vec3 q, Vec3 r, Vec3 s) {
  return boxes_overlap(p, q, r, s, s) && segments_intersect(p, q, r, s);
}

}  // namespace

std::vector<std::uint8_t> degenerate_triangles(const Mesh& mesh) {
  const auto idx = mesh.indices();
  std::vector<std::uint8_t> out(mesh.triangle_count());
  for (std::size_t t = 0; t < out.size(); ++t) {
    const Triangle tri = mesh.triangle(t);
    const bool repeated = idx[3 * t] == idx[3 * t + 1] || idx[3 * t + 1] == idx[3 * t + 2] || idx[3 * t] == idx[3 * t + 2];
    out[t] = (repeated || collinear(tri.v0, tri.v1, tri.v2)) ? 1 : 0;
  }
  return out;
}

bool meets_beyond_shared(const Mesh& mesh, std::span<const std::uint8_t> degenerate, std::uint32_t a,
                         std::uint32_t b) {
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
  if (degenerate[a] || degenerate[b]) return true;
  const Vec3 A[3] = {ta.v0, ta.v1, ta.v2}, B[3] = {tb.v0, tb.v1, tb.v2};
  if (shared == 1) {
    int sa = 0;
    while (in_b[sa] < 0) ++sa;
    const int sb = in_b[sa];
    // The contact, a convex set containing the shared vertex s, is more than s iff its far end (on an edge
    // opposite s) differs from s: test both opposite edges against the other triangle.
    return segment_meets_triangle(A[(sa + 1) % 3], A[(sa + 2) % 3], B[0], B[1], B[2]) ||
           segment_meets_triangle(B[(sb + 1) % 3], B[(sb + 2) % 3], A[0], A[1], A[2]);
  }
  // One shared edge uv, opposite corners wa (of a) and wb (of b).
  int wa = 0;
  while (in_b[wa] >= 0) ++wa;
  const int wb = 3 - in_b[(wa + 1) % 3] - in_b[(wa + 2) % 3];
  const Vec3 u = A[(wa + 1) % 3], v = A[(wa + 2) % 3];
  // Not coplanar: the planes meet in the line uv, so the triangles meet only on their shared edge.
  if (orient3d(u, v, A[wa], B[wb]) != 0) return false;
  return point_in_triangle(A[wa], B[0], B[1], B[2]) || point_in_triangle(B[wb], A[0], A[1], A[2]) ||
         segments_meet(u, A[wa], v, B[wb]) || segments_meet(v, A[wa], u, B[wb]);
}

}  // namespace mq::detail
