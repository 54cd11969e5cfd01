// Ray primitives: watertight ray/triangle and the slab test, against float64 references and named edge cases.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "meshquery/meshquery.hpp"
#include "support/reference64.hpp"
#include "support/scenes.hpp"

using namespace mq;

namespace {

constexpr float nan_f = std::numeric_limits<float>::quiet_NaN();

// Rays that must miss everything (types.hpp): NaN/inf origin or direction, zero direction, NaN or inverted range.
std::vector<Ray> bad_rays() {
  const Vec3 o{0.2f, 0.2f, 1.0f}, d{0, 0, -1};
  return {
      {{nan_f, 0.2f, 1}, d},         {{0.2f, inf, 1}, d},  {o, {0, nan_f, -1}},  {o, {0, 0, -inf}},
      {o, {0, 0, 0}},                {o, d, nan_f, inf},   {o, d, 0.0f, nan_f},  {o, d, 2.0f, 1.0f},
      {o, {0, 0, -1e-45f}},          {o, d, inf, inf},     {o, d, -inf, -inf},
  };
}

}  // namespace

TEST_CASE("rays: watertight ray/triangle agrees with a float64 Moller-Trumbore on 1e5 random cases") {
  test::Rng rng(11);
  int hits = 0, disagreements_near_edge = 0;
  double max_t_err = 0, max_uv_err = 0;
  for (int i = 0; i < 100000; ++i) {
    const Vec3 a = rng.point_in({{-1, -1, -1}, {1, 1, 1}}), b = rng.point_in({{-1, -1, -1}, {1, 1, 1}}),
               c = rng.point_in({{-1, -1, -1}, {1, 1, 1}});
    const Vec3 o = rng.point_in({{-3, -3, -3}, {3, 3, 3}});
    // Aim at a random point of the triangle's plane near it, so about half the rays hit.
    const float s = rng.uniform(-0.3f, 1.0f), t = rng.uniform(-0.3f, 1.0f);
    const Vec3 target = a + (b - a) * s + (c - a) * t;
    const Vec3 d = (target - o) * rng.uniform(0.1f, 10.0f);
    const Ray ray{o, d, 0.0f, inf};
    const RayHit h = intersect_ray_triangle(ray, a, b, c);
    double rt, ru, rv;
    const bool rhit = ref::ray_triangle(ref::d3(o), ref::d3(d), ref::d3(a), ref::d3(b), ref::d3(c), rt, ru, rv) &&
                      rt >= 0.0;
    if (h.hit != rhit) {
      // Only allowed where the reference point lies within rounding of an edge.
      const double m = std::min({ru, rv, 1.0 - ru - rv});
      CHECK_MESSAGE(std::fabs(m) < 1e-5, "case " << i);
      ++disagreements_near_edge;
      continue;
    }
    if (!rhit) continue;
    ++hits;
    // Tolerances: t relative to the ray-frame extent, u/v relative to 1 (the triangle is O(1) in size).
    const double ext = std::max({ref::dist(ref::d3(a), ref::d3(o)), ref::dist(ref::d3(b), ref::d3(o)),
                                 ref::dist(ref::d3(c), ref::d3(o))}) / ref::norm(ref::d3(d));
    const ref::D3 n = ref::cross(ref::d3(b) - ref::d3(a), ref::d3(c) - ref::d3(a));
    const double cosang = std::fabs(ref::dot(n, ref::d3(d))) / (ref::norm(n) * ref::norm(ref::d3(d)));
    const double te = std::fabs(h.t - rt) / ext * cosang;
    // u, v relative to the triangle's conditioning: scale by the ratio of |e1||e2| to the doubled area.
    const double area2 = ref::norm(ref::cross(ref::d3(b) - ref::d3(a), ref::d3(c) - ref::d3(a)));
    const double cond = ref::norm(ref::d3(b) - ref::d3(a)) * ref::norm(ref::d3(c) - ref::d3(a)) / area2 *
                        std::max(1.0, ext * ref::norm(ref::d3(d)));
    const double ue = std::max(std::fabs(h.u - ru), std::fabs(h.v - rv)) / cond * cosang;
    max_t_err = std::max(max_t_err, te);
    max_uv_err = std::max(max_uv_err, ue);
    CHECK_MESSAGE(te < 2e-6, "case " << i << " t " << h.t << " ref " << rt);
    CHECK_MESSAGE(ue < 2e-6, "case " << i << " u " << h.u << " ref " << ru << " v " << h.v << " ref " << rv);
  }
  MESSAGE("hits " << hits << ", near-edge disagreements " << disagreements_near_edge << ", max rel t err "
                  << max_t_err << ", max scaled uv err " << max_uv_err);
  CHECK(hits > 25000);
  CHECK(disagreements_near_edge < 20);
}

TEST_CASE("rays: a ray through a shared edge or vertex hits, and both sharing triangles report it") {
  const Vec3 a{0, 0, 0}, b{1, 0, 0}, c{0, 1, 0}, d{1, 1, 0}, e{2, 0, 0}, f{1, -1, 0};
  // Triangles abc and bdc share the edge b-c; (0.5, 0.5, 0) lies exactly on it. Dyadic directions so the ray
  // passes exactly through the edge point and the vertex b (shared by abc, bdc, bed, bfe, bf... around it).
  for (const Vec3 dir : {Vec3{0, 0, -1}, Vec3{0.25f, -0.125f, -1}, Vec3{-1, 0.75f, -0.125f},
                         Vec3{0.0078125f, 0.5f, -0.015625f}}) {
    const Ray ray{Vec3{0.5f, 0.5f, 0} - dir * 2.0f, dir};
    const RayHit h1 = intersect_ray_triangle(ray, a, b, c), h2 = intersect_ray_triangle(ray, b, d, c);
    CHECK(h1.hit);
    CHECK(h2.hit);
    CHECK(h1.t == doctest::Approx(2.0f));
    // The shared vertex b: every triangle around it reports the hit.
    const Ray rv{b - dir * 3.0f, dir};
    CHECK(intersect_ray_triangle(rv, a, b, c).hit);
    CHECK(intersect_ray_triangle(rv, b, d, c).hit);
    CHECK(intersect_ray_triangle(rv, b, e, d).hit);
    CHECK(intersect_ray_triangle(rv, f, e, b).hit);
    CHECK(intersect_ray_triangle(rv, a, f, b).hit);
  }
}

TEST_CASE("rays: closed perturbed spheres are watertight at scales 1e-3..1e3 and offsets up to 2e5") {
  struct Config {
    float scale;
    Vec3 offset;
  };
  std::vector<Config> configs;
  for (float s : {1e-3f, 1e-2f, 1e-1f, 1.0f, 1e1f, 1e2f, 1e3f}) configs.push_back({s, {}});
  for (float s : {1e1f, 1e2f, 1e3f}) {
    configs.push_back({s, {1e5f, 0, 0}});
    configs.push_back({s, {148376.0f, 1234.0f, -223423.0f}});
  }
  std::size_t rays_total = 0;
  for (const Config& cfg : configs) {
    const Mesh m = test::sphere(10, 20, cfg.scale, cfg.offset, 0.2f, 5);
    const Scene scene = Scene::build(m, {.structure = Structure::naive});
    const std::span<const Vec3> pos = m.positions();
    // Origins: the centre and two off-centre points well inside.
    const Vec3 origins[] = {cfg.offset, cfg.offset + Vec3{0.3f, -0.2f, 0.1f} * cfg.scale};
    std::vector<Vec3> targets(pos.begin(), pos.end());  // exactly at every vertex
    const std::span<const std::uint32_t> idx = m.indices();
    for (std::size_t t = 0; t < m.triangle_count(); ++t)  // and at points on every edge
      for (int k = 0; k < 3; ++k) {
        const Vec3 p = pos[idx[3 * t + k]], q = pos[idx[3 * t + (k + 1) % 3]];
        for (float f : {0.5f, 0.1f}) targets.push_back(p + (q - p) * f);
      }
    std::size_t misses = 0;
    for (const Vec3& o : origins)
      for (const Vec3& target : targets) {
        const Ray ray{o, target - o};
        if (ray.direction == Vec3{}) continue;
        ++rays_total;
        if (!scene.intersect(ray).is_hit()) ++misses;
      }
    CHECK_MESSAGE(misses == 0, "scale " << cfg.scale << " offset " << cfg.offset.x << ": " << misses << " misses");
  }
  MESSAGE(rays_total << " rays aimed at vertices and edges");
}

TEST_CASE("rays: hits exactly at tmin and tmax count, one ulp beyond does not") {
  test::Rng rng(5);
  int checked = 0;
  for (int i = 0; i < 20000; ++i) {
    const Vec3 a = rng.point_in({{-1, -1, -1}, {1, 1, 1}}), b = rng.point_in({{-1, -1, -1}, {1, 1, 1}}),
               c = rng.point_in({{-1, -1, -1}, {1, 1, 1}});
    const Vec3 o = rng.point_in({{-3, -3, -3}, {3, 3, 3}});
    const Vec3 d = (a + b + c) * (1.0f / 3.0f) - o;
    const RayHit h = intersect_ray_triangle({o, d, -inf, inf}, a, b, c);
    if (!h.hit) continue;
    ++checked;
    CHECK(intersect_ray_triangle({o, d, h.t, h.t}, a, b, c).hit);
    CHECK(intersect_ray_triangle({o, d, -inf, h.t}, a, b, c).hit);
    CHECK(intersect_ray_triangle({o, d, h.t, inf}, a, b, c).hit);
    CHECK_FALSE(intersect_ray_triangle({o, d, -inf, std::nextafter(h.t, -inf)}, a, b, c).hit);
    CHECK_FALSE(intersect_ray_triangle({o, d, std::nextafter(h.t, inf), inf}, a, b, c).hit);
  }
  CHECK(checked > 19000);
}

TEST_CASE("rays: NaN/inf rays, zero directions and inverted ranges miss triangles, boxes and scenes") {
  const Vec3 a{0, 0, 0}, b{1, 0, 0}, c{0, 1, 0};
  const Aabb box{{0, 0, 0}, {1, 1, 1}};
  const Scene naive = Scene::build(Mesh::from_soup(std::vector<Vec3>{a, b, c}), {.structure = Structure::naive});
  const Scene bbox = Scene::build(Mesh::from_soup(std::vector<Vec3>{a, b, c}), {.structure = Structure::bbox});
  CHECK(intersect_ray_triangle({{0.2f, 0.2f, 1}, {0, 0, -1}}, a, b, c).hit);  // the good version hits
  for (const Ray& r : bad_rays()) {
    CHECK_FALSE(intersect_ray_triangle(r, a, b, c).hit);
    CHECK(intersect_ray_triangle(r, a, b, c).t == inf);
    CHECK_FALSE(intersect_ray_aabb(r, box).hit);
    CHECK_FALSE(naive.intersect(r).is_hit());
    CHECK_FALSE(naive.occluded(r));
    CHECK_FALSE(bbox.intersect(r).is_hit());
    CHECK_FALSE(bbox.occluded(r));
  }
}

TEST_CASE("rays: zero-area triangles never hit") {
  test::Rng rng(3);
  for (int i = 0; i < 20000; ++i) {
    const Vec3 a = rng.point_in({{-1, -1, -1}, {1, 1, 1}}), c = rng.point_in({{-1, -1, -1}, {1, 1, 1}});
    const Vec3 o = rng.point_in({{-3, -3, -3}, {3, 3, 3}});
    const Vec3 target = a + (c - a) * rng.uniform(0, 1);
    const Ray ray{o, target - o};
    CHECK_FALSE(intersect_ray_triangle(ray, a, a, c).hit);  // a = b
    CHECK_FALSE(intersect_ray_triangle(ray, a, c, a).hit);  // a = c
    CHECK_FALSE(intersect_ray_triangle(ray, c, a, a).hit);  // b = c
    CHECK_FALSE(intersect_ray_triangle({o, a - o}, a, a, a).hit);  // a point, aimed at exactly
    CHECK_FALSE(intersect_ray_triangle({o, a - o}, a, a, c).hit);
  }
  // Axis-aligned collinear corners, rays along and across their line.
  const Vec3 p{0, 0, 0}, q{1, 0, 0}, r{2, 0, 0};
  CHECK_FALSE(intersect_ray_triangle({{0.5f, 0, 1}, {0, 0, -1}}, p, q, r).hit);
  CHECK_FALSE(intersect_ray_triangle({{-1, 0, 0}, {1, 0, 0}}, p, q, r).hit);
  CHECK_FALSE(intersect_ray_triangle({{0.5f, 1, 1}, {0, -1, -1}}, p, r, q).hit);
}

TEST_CASE("rays: slivers hit like a float64 reference away from their edges") {
  const Mesh m = test::slivers(9, 3000);
  test::Rng rng(4);
  int wrong = 0, hits = 0;
  for (std::size_t i = 0; i < m.triangle_count(); ++i) {
    const Triangle t = m.triangle(i);
    for (int k = 0; k < 10; ++k) {
      const Vec3 o = rng.point_in({{-1, -1, -1}, {2, 2, 2}});
      const float s = rng.uniform(0, 1), w = rng.uniform(0, 1);
      const Vec3 target = t.v0 + (t.v1 - t.v0) * s + (t.v2 - t.v0) * w * 0.5f;
      const Ray ray{o, target - o};
      const RayHit h = intersect_ray_triangle(ray, t.v0, t.v1, t.v2);
      double rt, ru, rv;
      const bool rhit = ref::ray_triangle(ref::d3(o), ref::d3(ray.direction), ref::d3(t.v0), ref::d3(t.v1),
                                          ref::d3(t.v2), rt, ru, rv) && rt >= 0;
      hits += h.hit;
      // A sliver is thinner than float resolution in places: only count disagreements with a clear margin.
      // Every third sliver is "collinear" in float (c = a + s (b - a), rounded): a sub-ulp sliver whose exact
      // shape neither float nor double resolves, so only the others are held to the reference.
      // Barycentrics of a thin triangle are ill-conditioned by |e1||e2| / (2 area), and by 1/cos for grazing rays:
      // scale the margin by both.
      const ref::D3 e1 = ref::d3(t.v1) - ref::d3(t.v0), e2 = ref::d3(t.v2) - ref::d3(t.v0), n = ref::cross(e1, e2);
      const double cond = ref::norm(e1) * ref::norm(e2) / ref::norm(n);
      const double cosang = std::fabs(ref::dot(n, ref::d3(ray.direction))) / (ref::norm(n) * ref::norm(ref::d3(ray.direction)));
      if (i % 3 != 0 && h.hit != rhit && std::min({ru, rv, 1 - ru - rv}) < -4e-6 * cond / cosang) ++wrong;
    }
  }
  CHECK(wrong == 0);
  MESSAGE(hits << " sliver hits");
}

TEST_CASE("rays: the slab test agrees with float64 on 1e5 random rays and boxes") {
  test::Rng rng(8);
  int hits = 0;
  for (int i = 0; i < 100000; ++i) {
    Vec3 lo = rng.point_in({{-2, -2, -2}, {2, 2, 2}});
    const Vec3 hi = lo + Vec3{rng.uniform(0, 2), rng.uniform(0, 2), rng.uniform(0, 2)};
    const Vec3 o = rng.point_in({{-4, -4, -4}, {4, 4, 4}});
    const Vec3 aim = (lo + hi) * 0.5f + rng.direction() * 1.5f;
    const Vec3 d = (aim - o) * rng.uniform(0.1f, 2.0f);
    const float tmin = rng.uniform(-1, 1), tmax = tmin + rng.uniform(0, 5);
    const RayInterval r = intersect_ray_aabb({o, d, tmin, tmax}, {lo, hi});
    double tn, tf;
    bool rh = ref::ray_box(ref::d3(o), ref::d3(d), ref::d3(lo), ref::d3(hi), tn, tf);
    tn = std::max(tn, double(tmin));
    tf = std::min(tf, double(tmax));
    rh = rh && tn <= tf;
    const double tol = 1e-6 * (1.0 + std::fabs(tn) + std::fabs(tf));
    if (r.hit != rh) {
      CHECK_MESSAGE(std::fabs(tn - tf) < tol, "case " << i);
      continue;
    }
    if (!rh) continue;
    ++hits;
    CHECK(std::fabs(r.tnear - tn) <= tol);
    CHECK(std::fabs(r.tfar - tf) <= tol);
  }
  CHECK(hits > 5000);
}

TEST_CASE("rays: slab test with zero, tiny and signed-zero direction components") {
  const Aabb box{{0, 0, 0}, {1, 1, 1}};
  // Parallel to x = 0 face, lying in it: closed boxes hit; just outside misses.
  CHECK(intersect_ray_aabb({{0, 0.5f, -1}, {0, 0, 1}}, box).hit);
  CHECK(intersect_ray_aabb({{1, 0.5f, -1}, {0, 0, 1}}, box).hit);
  CHECK(intersect_ray_aabb({{-0.0f, 0.5f, -1}, {-0.0f, 0, 1}}, box).hit);
  CHECK_FALSE(intersect_ray_aabb({{std::nextafter(0.0f, -1.0f), 0.5f, -1}, {0, 0, 1}}, box).hit);
  CHECK_FALSE(intersect_ray_aabb({{std::nextafter(1.0f, 2.0f), 0.5f, -1}, {0, -0.0f, 1}}, box).hit);
  // Along an edge and through a corner.
  CHECK(intersect_ray_aabb({{0, 0, -1}, {0, 0, 1}}, box).hit);
  CHECK(intersect_ray_aabb({{-1, -1, -1}, {1, 1, 1}}, box).hit);
  // Subnormal components (1/d = inf) at a face: no NaN, correct interval.
  const RayInterval s = intersect_ray_aabb({{0, 0.5f, 0.5f}, {-1e-45f, 0, 1}}, box);
  CHECK(s.hit);
  CHECK(s.tnear == 0.0f);
  CHECK(s.tfar == 0.0f);
  CHECK(intersect_ray_aabb({{0.5f, 0.5f, 0.5f}, {1e-45f, 1e-45f, 1}}, box).hit);
  // t-range clipping, inclusive; a box behind the ray misses.
  const RayInterval c = intersect_ray_aabb({{-1, 0.5f, 0.5f}, {1, 0, 0}, 0.0f, 1.0f}, box);
  CHECK(c.hit);
  CHECK(c.tnear == 1.0f);
  CHECK(c.tfar == 1.0f);
  CHECK_FALSE(intersect_ray_aabb({{-1, 0.5f, 0.5f}, {1, 0, 0}, 0.0f, std::nextafter(1.0f, 0.0f)}, box).hit);
  CHECK_FALSE(intersect_ray_aabb({{2, 0.5f, 0.5f}, {1, 0, 0}}, box).hit);
  // Empty and NaN boxes miss.
  CHECK_FALSE(intersect_ray_aabb({{0.5f, 0.5f, -1}, {0, 0, 1}}, Aabb{}).hit);
  CHECK_FALSE(intersect_ray_aabb({{0.5f, 0.5f, -1}, {0, 0, 1}}, Aabb{{0, nan_f, 0}, {1, 1, 1}}).hit);
}

TEST_CASE("rays: ray/plane against float64 (1e5 random), parallel and bad input") {
  test::Rng rng(9);
  int hits = 0;
  for (int i = 0; i < 100000; ++i) {
    const Vec3 o = rng.point_in({{-2, -2, -2}, {2, 2, 2}}), d = rng.direction() * rng.uniform(0.1f, 3.0f);
    const Vec3 n = rng.direction();
    const float c = rng.uniform(-1, 1);
    const RayHit h = intersect_ray_plane({o, d, 0.0f, inf}, n, c);
    const double nd = ref::dot(ref::d3(n), ref::d3(d)), t = (c - ref::dot(ref::d3(n), ref::d3(o))) / nd;
    if (t < -1e-6 * std::fabs(t)) {
      CHECK_FALSE(h.hit);
      continue;
    }
    if (t < 1e-6) continue;  // within rounding of tmin
    REQUIRE(h.hit);
    ++hits;
    CHECK(std::fabs(h.t - t) <= 1.2e-7 * std::fabs(t));
  }
  CHECK(hits > 30000);
  CHECK(intersect_ray_plane({{0, 0, 5}, {0, 0, -1}}, {0, 0, 1}, 1.0f).t == 4.0f);
  CHECK(intersect_ray_plane({{0, 0, 5}, {0, 0, -1}, 0.0f, 4.0f}, {0, 0, 1}, 1.0f).hit);  // at tmax
  CHECK_FALSE(intersect_ray_plane({{0, 0, 5}, {0, 0, -1}, 0.0f, 3.99f}, {0, 0, 1}, 1.0f).hit);
  CHECK_FALSE(intersect_ray_plane({{0, 0, 5}, {1, 0, 0}}, {0, 0, 1}, 1.0f).hit);  // parallel
  CHECK_FALSE(intersect_ray_plane({{0, 0, 1}, {1, 0, 0}}, {0, 0, 1}, 1.0f).hit);  // in the plane
  CHECK_FALSE(intersect_ray_plane({{0, 0, 5}, {0, 0, 1}}, {0, 0, 1}, 1.0f).hit);  // behind
  CHECK_FALSE(intersect_ray_plane({{0, 0, 5}, {0, 0, -1}}, {0, 0, 0}, 1.0f).hit);
  CHECK_FALSE(intersect_ray_plane({{0, 0, 5}, {0, 0, -1}}, {0, 0, 1}, nan_f).hit);
  for (const Ray& r : bad_rays()) CHECK_FALSE(intersect_ray_plane(r, {0, 0, 1}, 0.5f).hit);
}

TEST_CASE("rays: huge coordinates (1e15..1e30) hit with finite t, like a float64 reference") {
  for (float s : {1e10f, 1e15f, 1e18f, 1e20f, 1e25f, 1e30f}) {
    CAPTURE(s);
    const Vec3 a{-s, -s, 2 * s}, b{s, -s, 2 * s}, c{0, s, 3 * s};
    const Ray ray{{0.1f * s, -0.2f * s, -s}, {0.05f * s, 0.02f * s, s}};
    const RayHit h = intersect_ray_triangle(ray, a, b, c);
    double t, u, v;
    REQUIRE(ref::ray_triangle(ref::d3(ray.origin), ref::d3(ray.direction), ref::d3(a), ref::d3(b), ref::d3(c), t, u, v));
    REQUIRE(h.hit);
    CHECK(std::isfinite(h.t));
    CHECK(h.t == doctest::Approx(t).epsilon(1e-5));
    CHECK(h.u == doctest::Approx(u).epsilon(1e-5));
    CHECK(h.v == doctest::Approx(v).epsilon(1e-5));
  }
}
