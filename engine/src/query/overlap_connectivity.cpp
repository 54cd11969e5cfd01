#include "query/overlap_connectivity.hpp"

#include <cmath>

namespace mq::detail {

namespace {

struct P {
  double x, y, z;
};
P sub(P a, P b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
P cross(P a, P b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
double dot(P a, P b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
double norm(P a) { return std::sqrt(dot(a, a)); }
P to_p(Vec3 v) { return {v.x, v.y, v.z}; }

constexpr double rel_tol = 1e-12;

/// Sign of the volume of (a, b, c, d) with a relative dead zone: -1, 0 (within tolerance) or +1.
int orient(P a, P b, P c, P d) {
  const P ab = sub(b, a), ac = sub(c, a), ad = sub(d, a);
  const double det = dot(cross(ab, ac), ad);
  const double tol = rel_tol * norm(ab) * norm(ac) * norm(ad);
  return det > tol ? 1 : (det < -tol ? -1 : 0);
}

/// The 2D coordinates of p in the plane with normal n (the dominant axis dropped).
struct P2 {
  double x, y;
};
P2 project(P p, P n) {
  const double ax = std::fabs(n.x), ay = std::fabs(n.y), az = std::fabs(n.z);
  if (ax >= ay && ax >= az) return {p.y, p.z};
  if (ay >= az) return {p.z, p.x};
  return {p.x, p.y};
}
int orient2(P2 a, P2 b, P2 c) {
  const double ux = b.x - a.x, uy = b.y - a.y, vx = c.x - a.x, vy = c.y - a.y;
  const double det = ux * vy - uy * vx;
  const double tol = rel_tol * std::hypot(ux, uy) * std::hypot(vx, vy);
  return det > tol ? 1 : (det < -tol ? -1 : 0);
}
bool on_segment2(P2 p, P2 a, P2 b) {  // p collinear with ab: within its bounding range
  return std::fmin(a.x, b.x) <= p.x && p.x <= std::fmax(a.x, b.x) && std::fmin(a.y, b.y) <= p.y &&
         p.y <= std::fmax(a.y, b.y);
}
bool segments_meet2(P2 p, P2 q, P2 a, P2 b) {
  const int o1 = orient2(p, q, a), o2 = orient2(p, q, b), o3 = orient2(a, b, p), o4 = orient2(a, b, q);
  if (o1 * o2 < 0 && o3 * o4 < 0) return true;
  return (o1 == 0 && on_segment2(a, p, q)) || (o2 == 0 && on_segment2(b, p, q)) || (o3 == 0 && on_segment2(p, a, b)) ||
         (o4 == 0 && on_segment2(q, a, b));
}
bool point_in_triangle2(P2 p, P2 a, P2 b, P2 c) {
  const int o1 = orient2(a, b, p), o2 = orient2(b, c, p), o3 = orient2(c, a, p);
  return (o1 >= 0 && o2 >= 0 && o3 >= 0) || (o1 <= 0 && o2 <= 0 && o3 <= 0);
}

/// Closed segment pq against the closed, non-degenerate triangle abc with normal n.
bool segment_meets_triangle(P p, P q, P a, P b, P c, P n) {
  // Boxes first: most opposite edges are far from the other triangle.
  if (std::fmax(p.x, q.x) < std::fmin(a.x, std::fmin(b.x, c.x)) || std::fmin(p.x, q.x) > std::fmax(a.x, std::fmax(b.x, c.x)) ||
      std::fmax(p.y, q.y) < std::fmin(a.y, std::fmin(b.y, c.y)) || std::fmin(p.y, q.y) > std::fmax(a.y, std::fmax(b.y, c.y)) ||
      std::fmax(p.z, q.z) < std::fmin(a.z, std::fmin(b.z, c.z)) || std::fmin(p.z, q.z) > std::fmax(a.z, std::fmax(b.z, c.z)))
    return false;
  const int sp = orient(a, b, c, p), sq = orient(a, b, c, q);
  if (sp * sq > 0) return false;  // both strictly on one side
  if (sp == 0 && sq == 0) {       // in the plane: a 2D test
    const P2 p2 = project(p, n), q2 = project(q, n), a2 = project(a, n), b2 = project(b, n), c2 = project(c, n);
    return point_in_triangle2(p2, a2, b2, c2) || point_in_triangle2(q2, a2, b2, c2) || segments_meet2(p2, q2, a2, b2) ||
           segments_meet2(p2, q2, b2, c2) || segments_meet2(p2, q2, c2, a2);
  }
  // Crossing the plane: inside iff pq passes on one side of all three edges (tetrahedron volume signs).
  const int s1 = orient(p, q, a, b), s2 = orient(p, q, b, c), s3 = orient(p, q, c, a);
  return (s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0);
}

/// Closed point w against the closed, non-degenerate triangle abc with normal n.
bool point_in_triangle(P w, P a, P b, P c, P n) {
  if (orient(a, b, c, w) != 0) return false;
  return point_in_triangle2(project(w, n), project(a, n), project(b, n), project(c, n));
}

/// Closed segments pq and rs lying in the plane with normal n (either triangle's): they meet only if coplanar.
bool segments_meet(P p, P q, P r, P s, P n) {
  if (orient(p, q, r, s) != 0) return false;
  return segments_meet2(project(p, n), project(q, n), project(r, n), project(s, n));
}

bool degenerate(P a, P b, P c) {
  const P ab = sub(b, a), ac = sub(c, a);
  return !(norm(cross(ab, ac)) > rel_tol * norm(ab) * norm(ac));
}

}  // namespace

int shared_corners(const Mesh& mesh, std::uint32_t a, std::uint32_t b) {
  const auto idx = mesh.indices();
  int n = 0;
  for (int i = 0; i < 3; ++i) {
    const std::uint32_t v = idx[3 * a + i];
    if (v == idx[3 * b] || v == idx[3 * b + 1] || v == idx[3 * b + 2]) ++n;
  }
  // A triangle listing one index twice would count it twice: count distinct shared indices.
  if (n > 1 && (idx[3 * a] == idx[3 * a + 1] || idx[3 * a + 1] == idx[3 * a + 2] || idx[3 * a] == idx[3 * a + 2])) {
    n = 0;
    for (int i = 0; i < 3; ++i) {
      const std::uint32_t v = idx[3 * a + i];
      bool seen = false;
      for (int k = 0; k < i; ++k) seen = seen || idx[3 * a + k] == v;
      if (!seen && (v == idx[3 * b] || v == idx[3 * b + 1] || v == idx[3 * b + 2])) ++n;
    }
  }
  return n;
}

bool meets_beyond_shared(const Mesh& mesh, std::uint32_t a, std::uint32_t b) {
  const auto idx = mesh.indices();
  const std::uint32_t ia[3] = {idx[3 * a], idx[3 * a + 1], idx[3 * a + 2]};
  const std::uint32_t ib[3] = {idx[3 * b], idx[3 * b + 1], idx[3 * b + 2]};
  // Which corners of a appear in b (and where).
  int in_b[3], shared = 0;
  for (int i = 0; i < 3; ++i) {
    in_b[i] = -1;
    for (int j = 0; j < 3; ++j)
      if (ia[i] == ib[j]) in_b[i] = j;
    shared += in_b[i] >= 0 ? 1 : 0;
  }
  if (shared == 0 || shared == 3) return true;
  const auto pos = mesh.positions();
  const P A[3] = {to_p(pos[ia[0]]), to_p(pos[ia[1]]), to_p(pos[ia[2]])};
  const P B[3] = {to_p(pos[ib[0]]), to_p(pos[ib[1]]), to_p(pos[ib[2]])};
  if (degenerate(A[0], A[1], A[2]) || degenerate(B[0], B[1], B[2])) return true;
  const P na = cross(sub(A[1], A[0]), sub(A[2], A[0])), nb = cross(sub(B[1], B[0]), sub(B[2], B[0]));
  if (shared == 1) {
    int sa = 0;
    while (in_b[sa] < 0) ++sa;
    const int sb = in_b[sa];
    const P a1 = A[(sa + 1) % 3], a2 = A[(sa + 2) % 3], b1 = B[(sb + 1) % 3], b2 = B[(sb + 2) % 3];
    return segment_meets_triangle(a1, a2, B[0], B[1], B[2], nb) || segment_meets_triangle(b1, b2, A[0], A[1], A[2], na);
  }
  // shared == 2: corners u, v shared, w_a and w_b opposite.
  int wa = 0;
  while (in_b[wa] >= 0) ++wa;
  const int u = (wa + 1) % 3, v = (wa + 2) % 3;
  const int ub = in_b[u], vb = in_b[v], wb = 3 - ub - vb;
  const P U = A[u], V = A[v], Wa = A[wa], Wb = B[wb];
  (void)vb;
  return point_in_triangle(Wa, B[0], B[1], B[2], nb) || point_in_triangle(Wb, A[0], A[1], A[2], na) ||
         segments_meet(U, Wa, V, Wb, na) || segments_meet(V, Wa, U, Wb, na);
}

}  // namespace mq::detail
