// Intersection tests: triangle/triangle (orderings, swap, coplanar, touching), segments, lines, triangle/box and
// point tests, against float64 references and named cases.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "meshquery/meshquery.hpp"
#include "support/reference64.hpp"
#include "support/scenes.hpp"

using namespace mq;

namespace {

constexpr float nan_f = std::numeric_limits<float>::quiet_NaN();

using Tri = std::array<Vec3, 3>;

bool tt(const Tri& a, const Tri& b) { return triangles_intersect(a[0], a[1], a[2], b[0], b[1], b[2]); }

/// The answer for all 36 vertex orderings of both triangles and both argument orders; CHECKs they agree.
bool tt_all_orders(const Tri& a, const Tri& b) {
  static const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  const bool first = tt(a, b);
  int disagreements = 0;
  for (const auto& p : perms)
    for (const auto& q : perms) {
      const Tri pa{a[p[0]], a[p[1]], a[p[2]]}, qb{b[q[0]], b[q[1]], b[q[2]]};
      disagreements += (tt(pa, qb) != first) + (tt(qb, pa) != first);
    }
  CHECK(disagreements == 0);
  return first;
}

Tri random_tri(test::Rng& rng, float size) {
  const Vec3 c = rng.point_in({{0, 0, 0}, {1, 1, 1}});
  Tri t;
  for (Vec3& v : t) v = c + Vec3{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)} * size;
  return t;
}

ref::D3 r(Vec3 v) { return ref::d3(v); }

}  // namespace

TEST_CASE("intersections: triangle/triangle agrees with a float64 Moller interval test on 1e5 random pairs") {
  test::Rng rng(31);
  int hits = 0, disagreements = 0;
  for (int i = 0; i < 100000; ++i) {
    const Tri a = random_tri(rng, 0.4f), b = random_tri(rng, 0.4f);
    const bool got = tt(a, b);
    const bool want = ref::triangles_intersect(r(a[0]), r(a[1]), r(a[2]), r(b[0]), r(b[1]), r(b[2]));
    hits += got;
    disagreements += got != want;
  }
  MESSAGE(hits << " intersecting pairs, " << disagreements << " disagreements");
  CHECK(hits > 3000);
  CHECK(disagreements == 0);
}

TEST_CASE("intersections: triangle/triangle gives one answer for all 36 orderings and the swap") {
  test::Rng rng(32);
  int hits = 0;
  for (int i = 0; i < 3000; ++i) hits += tt_all_orders(random_tri(rng, 0.4f), random_tri(rng, 0.4f));
  CHECK(hits > 100);
  // Near-degenerate: b shares a's vertex, or has a vertex on a's edge (rounded), or lies almost in a's plane.
  for (int i = 0; i < 2000; ++i) {
    const Tri a = random_tri(rng, 0.4f);
    Tri b = random_tri(rng, 0.4f);
    b[0] = (i % 3 == 0) ? a[1] : a[0] + (a[1] - a[0]) * rng.uniform(0, 1);
    if (i % 3 == 2) b[1] = a[2] + (a[1] - a[2]) * rng.uniform(0, 1);
    tt_all_orders(a, b);
  }
}

TEST_CASE("intersections: touching counts as intersecting (vertex, edge, vertex on face), crossing too") {
  const Tri a{Vec3{0, 0, 0}, Vec3{1, 0, 0}, Vec3{0, 1, 0}};
  // Shared vertex only, b above the plane.
  CHECK(tt_all_orders(a, {Vec3{0, 0, 0}, Vec3{-1, 0, 1}, Vec3{0, -1, 1}}));
  // Shared edge, b folded out of plane.
  CHECK(tt_all_orders(a, {Vec3{1, 0, 0}, Vec3{0, 1, 0}, Vec3{1, 1, 1}}));
  // A vertex of b exactly on a's face.
  CHECK(tt_all_orders(a, {Vec3{0.25f, 0.25f, 0}, Vec3{0.25f, 0.25f, 1}, Vec3{1, 1, 1}}));
  // A vertex of b exactly on a's edge.
  CHECK(tt_all_orders(a, {Vec3{0.5f, 0.5f, 0}, Vec3{1, 1, 1}, Vec3{1, 1, -1}}));
  // b's edge touches a's vertex from outside.
  CHECK(tt_all_orders(a, {Vec3{1, -1, -1}, Vec3{1, 1, 1}, Vec3{2, 0, 0}}));
  // Proper crossing, and piercing through the interior.
  CHECK(tt_all_orders(a, {Vec3{0.2f, 0.2f, -1}, Vec3{0.2f, 0.2f, 1}, Vec3{-1, -1, 0.5f}}));
  // Just separated: one float step above the shared vertex, and a parallel plane.
  CHECK_FALSE(tt_all_orders(a, {Vec3{0, 0, 1e-30f}, Vec3{-1, 0, 1}, Vec3{0, -1, 1}}));
  CHECK_FALSE(tt_all_orders(a, {Vec3{0, 0, 1e-7f}, Vec3{1, 0, 1e-7f}, Vec3{0, 1, 1e-7f}}));
  // The line of b crosses a's plane inside a, but the triangle b stops short of it.
  CHECK_FALSE(tt_all_orders(a, {Vec3{0.2f, 0.2f, 0.1f}, Vec3{0.2f, 0.2f, 1}, Vec3{0.3f, 0.1f, 2}}));
}

TEST_CASE("intersections: coplanar triangles: overlapping, nested, touching, disjoint (1e5 random in z = 0)") {
  const Tri a{Vec3{0, 0, 0}, Vec3{4, 0, 0}, Vec3{0, 4, 0}};
  CHECK(tt_all_orders(a, {Vec3{1, 1, 0}, Vec3{5, 1, 0}, Vec3{1, 5, 0}}));          // overlapping
  CHECK(tt_all_orders(a, {Vec3{0.5f, 0.5f, 0}, Vec3{1, 0.5f, 0}, Vec3{0.5f, 1, 0}}));  // nested
  CHECK(tt_all_orders({Vec3{0.5f, 0.5f, 0}, Vec3{1, 0.5f, 0}, Vec3{0.5f, 1, 0}}, a));  // nested, other way
  CHECK(tt_all_orders(a, {Vec3{4, 0, 0}, Vec3{5, 0, 0}, Vec3{5, 1, 0}}));          // touching at a vertex
  CHECK(tt_all_orders(a, {Vec3{4, 0, 0}, Vec3{0, 4, 0}, Vec3{4, 4, 0}}));          // sharing an edge
  CHECK(tt_all_orders(a, {Vec3{2, 2, 0}, Vec3{4, 4, 0}, Vec3{5, 1, 0}}));          // vertex on edge
  CHECK_FALSE(tt_all_orders(a, {Vec3{3, 3, 0}, Vec3{5, 3, 0}, Vec3{3, 5, 0}}));    // disjoint (just beyond)
  CHECK_FALSE(tt_all_orders(a, {Vec3{-1, -1, 0}, Vec3{-2, -1, 0}, Vec3{-1, -2, 0}}));
  // Coplanar in a tilted plane x + y + z = 1 with exact dyadic coordinates.
  const Tri t{Vec3{1, 0, 0}, Vec3{0, 1, 0}, Vec3{0, 0, 1}};
  CHECK(tt_all_orders(t, {Vec3{0.5f, 0.5f, 0}, Vec3{0.5f, 0, 0.5f}, Vec3{0.75f, 0.5f, -0.25f}}));
  CHECK_FALSE(tt_all_orders(t, {Vec3{1, 0.5f, -0.5f}, Vec3{1, 1, -1}, Vec3{1.5f, 0.5f, -1}}));
  // Random coplanar pairs against a float64 2D reference (exact enough in z = 0).
  test::Rng rng(33);
  int hits = 0, disagreements = 0;
  for (int i = 0; i < 100000; ++i) {
    Tri p = random_tri(rng, 0.3f), q = random_tri(rng, 0.3f);
    for (Vec3& v : p) v.z = 0;
    for (Vec3& v : q) v.z = 0;
    const bool got = tt(p, q);
    hits += got;
    disagreements += got != ref::triangles_intersect_2d(r(p[0]), r(p[1]), r(p[2]), r(q[0]), r(q[1]), r(q[2]));
  }
  MESSAGE(hits << " coplanar intersecting pairs");
  CHECK(disagreements == 0);
  CHECK(hits > 10000);
}

TEST_CASE("intersections: exactly coplanar pairs in tilted planes (integer lattice, 2e4 random, all orderings)") {
  // Points o + s u + t v with integer o, u, v, s, t are exactly coplanar floats; the plane is tilted, so only
  // exact predicates see it as coplanar. Reference: the 2D test on the xy projection (exact for these integers).
  test::Rng rng(38);
  int hits = 0, wrong = 0;
  for (int i = 0; i < 20000; ++i) {
    auto ri = [&](int n) { return float(int(rng.below(2 * n + 1)) - n); };
    // Up to 2^23 (exact floats), large enough that double products of three differences are inexact.
    const Vec3 o{ri(1 << 21), ri(1 << 21), ri(1 << 21)}, u{ri(1 << 13), ri(1 << 13), ri(1 << 13)},
        v{ri(1 << 13), ri(1 << 13), ri(1 << 13)};
    const Vec3 nrm = cross(u, v);
    if (nrm.z == 0) continue;  // keep the xy projection injective
    auto pt = [&] { return o + u * ri(180) + v * ri(180); };
    const Tri a{pt(), pt(), pt()}, b{pt(), pt(), pt()};
    const bool got = i < 2000 ? tt_all_orders(a, b) : tt(a, b);
    hits += got;
    ref::D3 A[3], B[3];
    for (int k = 0; k < 3; ++k) A[k] = {a[k].x, a[k].y, 0}, B[k] = {b[k].x, b[k].y, 0};
    wrong += got != ref::triangles_intersect_2d(A[0], A[1], A[2], B[0], B[1], B[2]);
  }
  CHECK(wrong == 0);
  CHECK(hits > 2000);
}

TEST_CASE("intersections: degenerate triangles (segments, points) and bad input") {
  const Tri a{Vec3{0, 0, 0}, Vec3{1, 0, 0}, Vec3{0, 1, 0}};
  CHECK(tt_all_orders(a, {Vec3{0.2f, 0.2f, -1}, Vec3{0.2f, 0.2f, 1}, Vec3{0.2f, 0.2f, 1}}));  // a = b needle
  CHECK(tt_all_orders(a, {Vec3{0.2f, 0.2f, -1}, Vec3{0.2f, 0.2f, 0}, Vec3{0.2f, 0.2f, 1}}));  // collinear
  CHECK_FALSE(tt_all_orders(a, {Vec3{2, 2, -1}, Vec3{2, 2, 0}, Vec3{2, 2, 1}}));
  CHECK(tt_all_orders(a, {Vec3{0.25f, 0.25f, 0}, Vec3{0.25f, 0.25f, 0}, Vec3{0.25f, 0.25f, 0}}));  // point in face
  CHECK_FALSE(tt_all_orders(a, {Vec3{0.25f, 0.25f, 1}, Vec3{0.25f, 0.25f, 1}, Vec3{0.25f, 0.25f, 1}}));
  // Two collinear triangles (segments) crossing, and overlapping along a line.
  CHECK(tt_all_orders({Vec3{0, 0, 0}, Vec3{1, 1, 1}, Vec3{2, 2, 2}}, {Vec3{0, 2, 0}, Vec3{1, 1, 1}, Vec3{2, 0, 2}}));
  CHECK(tt_all_orders({Vec3{0, 0, 0}, Vec3{1, 0, 0}, Vec3{2, 0, 0}}, {Vec3{1.5f, 0, 0}, Vec3{3, 0, 0}, Vec3{4, 0, 0}}));
  CHECK_FALSE(tt_all_orders({Vec3{0, 0, 0}, Vec3{1, 0, 0}, Vec3{2, 0, 0}}, {Vec3{0, 1, 0}, Vec3{1, 1, 0}, Vec3{2, 1, 0}}));
  CHECK_FALSE(triangles_intersect({nan_f, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 0}, {1, 0, 0}, {0, 1, 0}));
  CHECK_FALSE(triangles_intersect({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 0}, {inf, 0, 0}, {0, 1, 0}));
}

TEST_CASE("intersections: a twice-subdivided flat triangle only touches itself, at any scale") {
  for (float scale : {1e-3f, 1.0f, 10.0f, 1e4f}) {
    const Mesh m = test::subdivide(Mesh::from_soup(std::vector<Vec3>{{0, 0, 0}, {scale, 0, 0}, {0, scale, 0}}), 2);
    // Coplanar neighbours touch (policy: intersecting); non-adjacent ones must not intersect.
    int touching = 0;
    for (std::size_t i = 0; i < m.triangle_count(); ++i)
      for (std::size_t j = i + 1; j < m.triangle_count(); ++j) {
        const Triangle p = m.triangle(i), q = m.triangle(j);
        const bool share = std::any_of(&p.v0, &p.v0 + 3, [&](Vec3 v) { return v == q.v0 || v == q.v1 || v == q.v2; });
        const bool got = triangles_intersect(p.v0, p.v1, p.v2, q.v0, q.v1, q.v2);
        if (!share) {
          CHECK_MESSAGE(!got, "scale " << scale << " pair " << i << "," << j);
        } else {
          touching += got;
        }
      }
    CHECK(touching > 0);
  }
}

TEST_CASE("intersections: segments in 2D and 3D against float64 (1e5 random each)") {
  test::Rng rng(34);
  int hits2 = 0, wrong2 = 0, hits3 = 0, wrong3 = 0;
  for (int i = 0; i < 100000; ++i) {
    const Vec2 a{rng.uniform(0, 1), rng.uniform(0, 1)}, b{rng.uniform(0, 1), rng.uniform(0, 1)},
        c{rng.uniform(0, 1), rng.uniform(0, 1)}, d{rng.uniform(0, 1), rng.uniform(0, 1)};
    const bool got = segments_intersect(a, b, c, d);
    hits2 += got;
    wrong2 += got != ref::segments_intersect_2d({a.x, a.y, 0}, {b.x, b.y, 0}, {c.x, c.y, 0}, {d.x, d.y, 0});
    CHECK(got == segments_intersect(d, c, b, a));
    // 3D: the same segments in the plane y = 0.25 (exact), and as random skew segments (never intersecting).
    const Vec3 A{a.x, 0.25f, a.y}, B{b.x, 0.25f, b.y}, C{c.x, 0.25f, c.y}, D{d.x, 0.25f, d.y};
    const bool got3 = segments_intersect(A, B, C, D);
    hits3 += got3;
    wrong3 += got3 != got;
    const Vec3 E = rng.point_in({{0, 0, 0}, {1, 1, 1}}), F = rng.point_in({{0, 0, 0}, {1, 1, 1}});
    if (ref::segment_segment_distance(r(A), r(B), r(E), r(F)) > 1e-6) CHECK_FALSE(segments_intersect(A, B, E, F));
  }
  CHECK(wrong2 == 0);
  CHECK(wrong3 == 0);
  CHECK(hits2 > 10000);
  // Named cases: touching endpoints, T-junction, collinear overlap / gap, zero-length segments, bad input.
  CHECK(segments_intersect(Vec2{0, 0}, Vec2{1, 1}, Vec2{1, 1}, Vec2{2, 0}));
  CHECK(segments_intersect(Vec2{0, 0}, Vec2{2, 0}, Vec2{1, 0}, Vec2{1, 5}));
  CHECK(segments_intersect(Vec2{0, 0}, Vec2{2, 0}, Vec2{1, 0}, Vec2{3, 0}));
  CHECK_FALSE(segments_intersect(Vec2{0, 0}, Vec2{1, 0}, Vec2{1.5f, 0}, Vec2{3, 0}));
  CHECK(segments_intersect(Vec2{0.5f, 0}, Vec2{0.5f, 0}, Vec2{0, 0}, Vec2{1, 0}));
  CHECK_FALSE(segments_intersect(Vec2{0.5f, 1e-30f}, Vec2{0.5f, 1e-30f}, Vec2{0, 0}, Vec2{1, 0}));
  CHECK(segments_intersect(Vec3{0, 0, 0}, Vec3{2, 2, 2}, Vec3{1, 1, 1}, Vec3{5, 1, 1}));
  CHECK(segments_intersect(Vec3{0, 0, 0}, Vec3{2, 2, 2}, Vec3{1, 1, 1}, Vec3{3, 3, 3}));
  CHECK_FALSE(segments_intersect(Vec3{0, 0, 0}, Vec3{2, 0, 0}, Vec3{1, -1, 1e-30f}, Vec3{1, 1, 1e-30f}));
  CHECK(segments_intersect(Vec3{0, 0, 0}, Vec3{2, 0, 0}, Vec3{1, -1, 0}, Vec3{1, 1, 0}));
  CHECK_FALSE(segments_intersect(Vec3{nan_f, 0, 0}, Vec3{2, 0, 0}, Vec3{1, -1, 0}, Vec3{1, 1, 0}));
  CHECK_FALSE(segments_intersect(Vec2{inf, 0}, Vec2{2, 0}, Vec2{1, -1}, Vec2{1, 1}));
}

TEST_CASE("intersections: segment/triangle") {
  const Vec3 a{0, 0, 0}, b{1, 0, 0}, c{0, 1, 0};
  CHECK(segment_intersects_triangle({0.2f, 0.2f, -1}, {0.2f, 0.2f, 1}, a, b, c));
  CHECK(segment_intersects_triangle({0.2f, 0.2f, 0}, {0.2f, 0.2f, 1}, a, b, c));   // endpoint on the face
  CHECK_FALSE(segment_intersects_triangle({0.2f, 0.2f, 1e-30f}, {0.2f, 0.2f, 1}, a, b, c));
  CHECK(segment_intersects_triangle({-1, 0.5f, 0}, {2, 0.5f, 0}, a, b, c));       // coplanar crossing
  CHECK(segment_intersects_triangle({0.1f, 0.1f, 0}, {0.2f, 0.1f, 0}, a, b, c));  // coplanar inside
  CHECK_FALSE(segment_intersects_triangle({1, 1, 0}, {2, 1, 0}, a, b, c));         // coplanar outside
  CHECK(segment_intersects_triangle({0.5f, 0.5f, -1}, {0.5f, 0.5f, 1}, a, b, c));  // through the edge
  CHECK(segment_intersects_triangle({1, 0, -1}, {1, 0, 1}, a, b, c));              // through the vertex
  CHECK(segment_intersects_triangle({0.5f, -1, 1}, {0.5f, 1, -1}, a, a, b));       // degenerate triangle
  CHECK(segment_intersects_triangle({0.3f, 0.3f, 0}, {0.3f, 0.3f, 0}, a, b, c));   // zero-length segment
}

TEST_CASE("intersections: 2D lines: intersecting, parallel, coincident (1e5 random)") {
  test::Rng rng(35);
  for (int i = 0; i < 100000; ++i) {
    const Vec2 n1{rng.uniform(-1, 1), rng.uniform(-1, 1)}, n2{rng.uniform(-1, 1), rng.uniform(-1, 1)};
    const float c1 = rng.uniform(-1, 1), c2 = rng.uniform(-1, 1);
    const LineIntersection2 l = line_line_2d(n1, c1, n2, c2);
    REQUIRE(l.relation == LineRelation::intersecting);
    // Reference: Cramer in long double; compare relative to the conditioning |n1||n2| / |det|.
    const long double det = (long double)n1.x * n2.y - (long double)n1.y * n2.x;
    const long double x = ((long double)c1 * n2.y - (long double)c2 * n1.y) / det;
    const long double y = ((long double)n1.x * c2 - (long double)n2.x * c1) / det;
    CHECK(std::fabs(double(l.point.x - x)) <= 1.2e-7 * std::fabs(double(x)) + 1e-30);
    CHECK(std::fabs(double(l.point.y - y)) <= 1.2e-7 * std::fabs(double(y)) + 1e-30);
    // Exactly parallel and coincident variants: scaling by powers of two is exact.
    CHECK(line_line_2d(n1, c1, n1 * 2.0f, c1 * 2.0f).relation == LineRelation::coincident);
    CHECK(line_line_2d(n1, c1, n1 * -0.5f, c1 * -0.5f).relation == LineRelation::coincident);
    if (c1 * 2.0f != c2) CHECK(line_line_2d(n1, c1, n1 * 2.0f, c2).relation == LineRelation::parallel);
  }
  CHECK(line_line_2d({1, 0}, 1, {0, 1}, 2).point == Vec2{1, 2});
  CHECK(line_line_2d({0, 0}, 1, {0, 1}, 2).relation == LineRelation::invalid);
  CHECK(line_line_2d({nan_f, 0}, 1, {0, 1}, 2).relation == LineRelation::invalid);
  CHECK(line_line_2d({1, 0}, inf, {0, 1}, 2).relation == LineRelation::invalid);
  // Nearly parallel: still an intersection (far away), decided exactly.
  CHECK(line_line_2d({1, 1}, 0, {1, std::nextafter(1.0f, 2.0f)}, 1).relation == LineRelation::intersecting);
}

TEST_CASE("intersections: triangle/box overlap agrees with float64 clipping on 1e5 random cases") {
  test::Rng rng(36);
  int hits = 0, wrong = 0;
  for (int i = 0; i < 100000; ++i) {
    const Vec3 lo = rng.point_in({{0, 0, 0}, {1, 1, 1}});
    const Vec3 hi = lo + Vec3{rng.uniform(0, 0.5f), rng.uniform(0, 0.5f), rng.uniform(0, 0.5f)};
    const Tri t = random_tri(rng, 0.3f);
    const bool got = triangle_overlaps_aabb(t[0], t[1], t[2], {lo, hi});
    hits += got;
    wrong += got != ref::triangle_box(r(t[0]), r(t[1]), r(t[2]), r(lo), r(hi));
  }
  MESSAGE(hits << " overlapping");
  CHECK(wrong == 0);
  CHECK(hits > 3000);
  const Aabb box{{0, 0, 0}, {1, 1, 1}};
  CHECK(triangle_overlaps_aabb({1, 0, 0}, {2, 0, 0}, {1, 1, 0}, box));      // touching a face
  CHECK(triangle_overlaps_aabb({1, 1, 1}, {2, 1, 1}, {1, 2, 1}, box));      // touching a corner
  CHECK(triangle_overlaps_aabb({-1, -1, 0.5f}, {3, -1, 0.5f}, {-1, 3, 0.5f}, box));  // box inside the triangle
  CHECK(triangle_overlaps_aabb({0.2f, 0.2f, 0.2f}, {0.3f, 0.2f, 0.2f}, {0.2f, 0.3f, 0.2f}, box));  // inside
  CHECK_FALSE(triangle_overlaps_aabb({1.5f, 0, 0}, {2, 0, 0}, {1.5f, 1, 0}, box));
  // Separated only by the edge-cross-product axis: the triangle passes near the (1,1,z) edge.
  CHECK_FALSE(triangle_overlaps_aabb({2.1f, 0, -1}, {0, 2.1f, -1}, {0, 2.1f, 2}, box));
  CHECK(triangle_overlaps_aabb({2, 0, -1}, {0, 2, -1}, {0, 2, 2}, box));
  CHECK(triangle_overlaps_aabb({0.5f, 0.5f, 0.5f}, {0.5f, 0.5f, 0.5f}, {0.5f, 0.5f, 0.5f}, box));  // a point
  CHECK(triangle_overlaps_aabb({0, 0, 0}, {0, 0, 0}, {0, 0, 0}, Aabb{{0, 0, 0}, {0, 0, 0}}));     // flat box
  CHECK_FALSE(triangle_overlaps_aabb({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, Aabb{}));
  CHECK_FALSE(triangle_overlaps_aabb({nan_f, 0, 0}, {1, 0, 0}, {0, 1, 0}, box));
}

TEST_CASE("intersections: point tests with explicit tolerances (1e5 random)") {
  test::Rng rng(37);
  for (int i = 0; i < 100000; ++i) {
    const Vec3 p = rng.point_in({{-1, -1, -1}, {1, 1, 1}}), a = rng.point_in({{-1, -1, -1}, {1, 1, 1}}),
               b = rng.point_in({{-1, -1, -1}, {1, 1, 1}});
    const float tol = rng.uniform(0, 1.5f);
    const double dp = ref::dist(r(p), r(a));
    const double ds = ref::dist(r(p), ref::closest_on_segment(r(p), r(a), r(b)));
    const ref::D3 d = r(b) - r(a);
    const double dl = ref::norm(ref::cross(r(p) - r(a), d)) / ref::norm(d);
    auto check = [&](bool got, double dist) {
      if (std::fabs(dist - tol) > 1e-6) CHECK(got == (dist <= tol));
    };
    check(points_coincide(p, a, tol), dp);
    check(point_on_segment(p, a, b, tol), ds);
    check(point_on_line(p, a, b - a, tol), dl);
  }
  CHECK(points_coincide({1, 2, 3}, {1, 2, 3}, 0.0f));
  CHECK_FALSE(points_coincide({1, 2, 3}, {1, 2, std::nextafter(3.0f, 4.0f)}, 0.0f));
  CHECK(points_coincide({0, 0, 0}, {3, 4, 0}, 5.0f));
  CHECK_FALSE(points_coincide({0, 0, 0}, {3, 4, 0}, std::nextafter(5.0f, 0.0f)));
  CHECK_FALSE(points_coincide({0, 0, 0}, {0, 0, 0}, -1.0f));
  CHECK_FALSE(points_coincide({nan_f, 0, 0}, {0, 0, 0}, inf));
  CHECK(point_on_line({5, 0, 0}, {0, 0, 0}, {1, 0, 0}, 0.0f));
  CHECK_FALSE(point_on_segment({5, 0, 0}, {0, 0, 0}, {1, 0, 0}, 3.9f));
  CHECK(point_on_segment({5, 0, 0}, {0, 0, 0}, {1, 0, 0}, 4.0f));
  CHECK(point_on_line({1, 1, 0}, {1, 1, 0}, {0, 0, 0}, 0.0f));  // zero direction: a point
}
