// Closest points: on triangles (against a float64 region method), degenerate triangles, huge coordinates.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include "meshquery/meshquery.hpp"
#include "support/reference64.hpp"
#include "support/scenes.hpp"

using namespace mq;

namespace {

constexpr float nan_f = std::numeric_limits<float>::quiet_NaN();

// Closest distance from p to the union of the three edges, in double.
double ref_edges_distance(Vec3 p, Vec3 a, Vec3 b, Vec3 c) {
  const ref::D3 P = ref::d3(p), A = ref::d3(a), B = ref::d3(b), C = ref::d3(c);
  return std::min({ref::dist(P, ref::closest_on_segment(P, A, B)), ref::dist(P, ref::closest_on_segment(P, A, C)),
                   ref::dist(P, ref::closest_on_segment(P, B, C))});
}

}  // namespace

TEST_CASE("closest: point on triangle agrees with a float64 region method on 1e5 random cases") {
  test::Rng rng(21);
  double max_err = 0;
  for (int i = 0; i < 100000; ++i) {
    const Aabb box{{-1, -1, -1}, {1, 1, 1}};
    const Vec3 a = rng.point_in(box), b = rng.point_in(box), c = rng.point_in(box);
    const Vec3 p = rng.point_in({{-3, -3, -3}, {3, 3, 3}});
    const TrianglePoint r = closest_point_on_triangle(p, a, b, c);
    double u, v;
    const ref::D3 q = ref::closest_on_triangle(ref::d3(p), ref::d3(a), ref::d3(b), ref::d3(c), u, v);
    const double dref = ref::dist(ref::d3(p), q);
    const double err = ref::dist(ref::d3(r.point), q);
    max_err = std::max(max_err, err);
    CHECK_MESSAGE(err <= 4e-7, "case " << i);
    CHECK(std::fabs(r.distance - dref) <= 1e-6 * dref + 1e-7);
    // Barycentrics reproduce the point.
    const Vec3 rebuilt = a * (1 - r.u - r.v) + b * r.u + c * r.v;
    CHECK(ref::dist(ref::d3(rebuilt), ref::d3(r.point)) <= 1e-6);
    CHECK(r.u >= 0.0f);
    CHECK(r.v >= 0.0f);
    CHECK(r.u + r.v <= 1.0f + 1e-6f);
  }
  MESSAGE("max point error " << max_err);
}

TEST_CASE("closest: coincident corners a = b != c behave as the segment ac") {
  const TrianglePoint r = closest_point_on_triangle({0.5f, 1, 0}, {0, 0, 0}, {0, 0, 0}, {1, 0, 0});
  CHECK(r.point == Vec3{0.5f, 0, 0});
  CHECK(r.distance == 1.0f);
  // Every corner ordering and every coincident pair.
  const Vec3 p{0.5f, 1, 0}, z{0, 0, 0}, x{1, 0, 0};
  for (const auto& [a, b, c] : {std::tuple{z, z, x}, std::tuple{z, x, z}, std::tuple{x, z, z}}) {
    const TrianglePoint s = closest_point_on_triangle(p, a, b, c);
    CHECK(s.point == Vec3{0.5f, 0, 0});
    const Vec3 rebuilt = a * (1 - s.u - s.v) + b * s.u + c * s.v;
    CHECK(rebuilt == Vec3{0.5f, 0, 0});
  }
  // All three corners equal: that point.
  CHECK(closest_point_on_triangle({3, 4, 0}, z, z, z).point == z);
  CHECK(closest_point_on_triangle({3, 4, 0}, z, z, z).distance == 5.0f);
}

TEST_CASE("closest: collinear triangles behave as their longest segment (1e5 random cases)") {
  test::Rng rng(22);
  for (int i = 0; i < 100000; ++i) {
    const Vec3 a = rng.point_in({{-1, -1, -1}, {1, 1, 1}});
    const Vec3 dir = rng.direction();
    // Three points on one line, exactly: dyadic multiples of a power-of-two-scaled direction keep them collinear
    // up to the rounding of a + k*dir, so compare against the nearest of the three edges (their union).
    const Vec3 b = a + dir * rng.uniform(-1, 1), c = a + dir * rng.uniform(-1, 1);
    const Vec3 p = rng.point_in({{-2, -2, -2}, {2, 2, 2}});
    const TrianglePoint r = closest_point_on_triangle(p, a, b, c);
    const double dref = ref_edges_distance(p, a, b, c);
    REQUIRE(std::isfinite(r.distance));
    CHECK_MESSAGE(std::fabs(r.distance - dref) <= 1e-6 * dref + 1e-6, "case " << i);
    CHECK(ref_edges_distance(r.point, a, b, c) <= 1e-6);
  }
}

TEST_CASE("closest: slivers and the standard sliver set stay on the triangle") {
  const Mesh m = test::slivers(12, 2000);
  test::Rng rng(23);
  for (std::size_t i = 0; i < m.triangle_count(); ++i) {
    const Triangle t = m.triangle(i);
    for (int k = 0; k < 20; ++k) {
      const Vec3 p = rng.point_in({{-0.5f, -0.5f, -0.5f}, {1.5f, 1.5f, 1.5f}});
      const TrianglePoint r = closest_point_on_triangle(p, t.v0, t.v1, t.v2);
      // Never farther than the edges; never closer than the (solid) triangle allows.
      const double de = ref_edges_distance(p, t.v0, t.v1, t.v2);
      CHECK(r.distance <= de * (1 + 1e-6) + 1e-7);
      CHECK(ref_edges_distance(r.point, t.v0, t.v1, t.v2) <= 1e-5);  // a sliver is within 1e-5 of its edges
    }
  }
}

TEST_CASE("closest: coordinates near 1e20 and FLT_MAX give finite answers; NaN/inf give distance inf") {
  const float big = 1e20f;
  const TrianglePoint r = closest_point_on_triangle({0.25f * big, 0.25f * big, big}, {0, 0, 0}, {big, 0, 0},
                                                    {0, big, 0});
  CHECK(r.point.x == doctest::Approx(0.25f * big));
  CHECK(r.point.z == 0.0f);
  CHECK(r.distance == doctest::Approx(big));
  CHECK(r.u == doctest::Approx(0.25f));
  const float m = std::numeric_limits<float>::max();
  const TrianglePoint s = closest_point_on_triangle({m, m, m}, {-m, -m, -m}, {-m, m, -m}, {m, -m, -m});
  CHECK(is_finite(s.point));
  CHECK_FALSE(std::isnan(s.distance));  // +inf allowed: the true distance exceeds FLT_MAX
  const TrianglePoint d = closest_point_on_triangle({1, 1, 1}, {big, big, 0}, {big, big, 0}, {-big, -big, 0});
  CHECK(is_finite(d.point));
  CHECK(d.point.z == 0.0f);
  CHECK(std::isfinite(d.distance));
  for (const Vec3 bad : {Vec3{nan_f, 0, 0}, Vec3{0, inf, 0}}) {
    const TrianglePoint n = closest_point_on_triangle(bad, {0, 0, 0}, {1, 0, 0}, {0, 1, 0});
    CHECK(n.distance == inf);
    CHECK(n.point == Vec3{0, 0, 0});
    CHECK(n.u == 0.0f);
    const TrianglePoint t = closest_point_on_triangle({0, 0, 0}, bad, {1, 0, 0}, {0, 1, 0});
    CHECK(t.distance == inf);
    CHECK_FALSE(std::isnan(t.point.x));
  }
}

TEST_CASE("closest: planes, lines and segments against float64 (1e5 random each)") {
  test::Rng rng(24);
  for (int i = 0; i < 100000; ++i) {
    const Vec3 p = rng.point_in({{-2, -2, -2}, {2, 2, 2}}), a = rng.point_in({{-1, -1, -1}, {1, 1, 1}}),
               b = rng.point_in({{-1, -1, -1}, {1, 1, 1}});
    const Vec3 n = rng.direction() * rng.uniform(0.1f, 10.0f);
    const float c = rng.uniform(-1, 1);
    // Plane: Q = P + (c - n.P) n / |n|^2.
    const ref::D3 N = ref::d3(n), P = ref::d3(p);
    const ref::D3 q = P + N * ((c - ref::dot(N, P)) / ref::dot(N, N));
    const Vec3 got = closest_point_on_plane(p, n, c);
    CHECK(ref::dist(ref::d3(got), q) <= 2.1e-7 * std::max(1.0, ref::norm(q)));
    // 2D line.
    const Vec2 g2 = closest_point_on_line(Vec2{p.x, p.y}, Vec2{n.x, n.y}, c);
    const double nn2 = double(n.x) * n.x + double(n.y) * n.y, k = (c - (double(n.x) * p.x + double(n.y) * p.y)) / nn2;
    CHECK(std::hypot(g2.x - (p.x + k * n.x), g2.y - (p.y + k * n.y)) <= 2.4e-7 * std::max(1.0, std::fabs(k) * 10));
    // 3D line through a along b - a.
    const ref::D3 A = ref::d3(a), D = ref::d3(b) - ref::d3(a);
    const ref::D3 ql = A + D * (ref::dot(P - A, D) / ref::dot(D, D));
    CHECK(ref::dist(ref::d3(closest_point_on_line(p, a, b - a)), ql) <= 4e-7 * std::max(1.0, ref::norm(ql)));
    // Segment.
    const SegmentPoint s = closest_point_on_segment(p, a, b);
    const ref::D3 qs = ref::closest_on_segment(P, A, ref::d3(b));
    CHECK(ref::dist(ref::d3(s.point), qs) <= 2.4e-7);
    CHECK(std::fabs(s.distance - ref::dist(P, qs)) <= 1e-6 * ref::dist(P, qs) + 1e-7);
    CHECK(ref::dist(ref::d3(a + (b - a) * s.t), qs) <= 1e-6);
    const Vec2 s2 = closest_point_on_segment(Vec2{p.x, p.y}, Vec2{a.x, a.y}, Vec2{b.x, b.y});
    const ref::D3 q2 = ref::closest_on_segment({p.x, p.y, 0}, {a.x, a.y, 0}, {b.x, b.y, 0});
    CHECK(std::hypot(s2.x - q2.x, s2.y - q2.y) <= 2.4e-7);
  }
  // Named cases.
  CHECK(closest_point_on_plane({1, 2, 3}, {0, 0, 1}, 1.0f) == Vec3{1, 2, 1});
  CHECK(closest_point_on_plane({1, 2, 3}, {0, 0, 2}, 2.0f) == Vec3{1, 2, 1});  // non-unit normal: same plane z = 1
  CHECK(closest_point_on_plane({1, 2, 3}, {0, 0, 0}, 1.0f) == Vec3{1, 2, 3});  // zero normal: p
  CHECK(closest_point_on_plane({1, 2, 3}, {nan_f, 0, 0}, 1.0f) == Vec3{1, 2, 3});
  CHECK(closest_point_on_point({1, 2, 3}, {4, 5, 6}) == Vec3{4, 5, 6});
  CHECK(closest_point_on_segment({5, 1, 0}, {0, 0, 0}, {2, 0, 0}).point == Vec3{2, 0, 0});   // clamped to b
  CHECK(closest_point_on_segment({-5, 1, 0}, {0, 0, 0}, {2, 0, 0}).point == Vec3{0, 0, 0});  // clamped to a
  CHECK(closest_point_on_segment({1, 1, 0}, {0, 0, 0}, {2, 0, 0}).t == 0.5f);
  CHECK(closest_point_on_segment({1, 1, 0}, {3, 3, 3}, {3, 3, 3}).point == Vec3{3, 3, 3});   // zero length
  CHECK(closest_point_on_segment({nan_f, 1, 0}, {0, 0, 0}, {2, 0, 0}).distance == inf);
  CHECK(closest_point_on_line({1, 5, 0}, {0, 0, 0}, {0, 0, 0}) == Vec3{0, 0, 0});
}

TEST_CASE("closest: 2D triangles: p inside is p, else the nearest edge (1e5 random, both windings)") {
  test::Rng rng(25);
  int inside = 0;
  for (int i = 0; i < 100000; ++i) {
    const Vec2 a{rng.uniform(-1, 1), rng.uniform(-1, 1)}, b{rng.uniform(-1, 1), rng.uniform(-1, 1)},
        c{rng.uniform(-1, 1), rng.uniform(-1, 1)}, p{rng.uniform(-2, 2), rng.uniform(-2, 2)};
    const Vec2 got = closest_point_on_triangle(p, a, b, c);
    CHECK(got == closest_point_on_triangle(p, c, b, a));
    double u, v;  // reference: the 3D region method on the z = 0 embedding
    const ref::D3 q = ref::closest_on_triangle({p.x, p.y, 0}, {a.x, a.y, 0}, {b.x, b.y, 0}, {c.x, c.y, 0}, u, v);
    CHECK(std::hypot(got.x - q.x, got.y - q.y) <= 3e-7);
    if (got == p) ++inside;
  }
  CHECK(inside > 1000);
  CHECK(closest_point_on_triangle(Vec2{0.25f, 0.25f}, Vec2{0, 0}, Vec2{1, 0}, Vec2{0, 1}) == Vec2{0.25f, 0.25f});
  CHECK(closest_point_on_triangle(Vec2{0.5f, 0.5f}, Vec2{0, 0}, Vec2{1, 0}, Vec2{0, 1}) == Vec2{0.5f, 0.5f});  // edge
  CHECK(closest_point_on_triangle(Vec2{2, 2}, Vec2{0, 0}, Vec2{1, 0}, Vec2{0, 1}) == Vec2{0.5f, 0.5f});
  CHECK(closest_point_on_triangle(Vec2{0.5f, 1}, Vec2{0, 0}, Vec2{0, 0}, Vec2{1, 0}) == Vec2{0.5f, 0});  // a = b
  CHECK(closest_point_on_triangle(Vec2{0.5f, 0}, Vec2{0, 0}, Vec2{2, 0}, Vec2{1, 0}) == Vec2{0.5f, 0});  // collinear
}
