// The BVH ray kernels (engine/src/query/ray_*): single-ray closest/any hit, packets of 8 and 16, TBB batches.
// Every kernel, for W = 4 and 8, is compared ray by ray (bitwise t, u, v and prim) with a brute-force loop over
// the scalar watertight test, with BvhScene::intersect_reference and with the naive scene.
#include <doctest/doctest.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <type_traits>
#include <vector>

#include "bvh/bvh_scene.hpp"
#include "math/watertight.hpp"
#include "query/ray_batch1.hpp"
#include "query/ray_interleaved.hpp"
#include "query/ray_node_test.hpp"
#include "support/scenes.hpp"
#include "support/width.hpp"

using namespace mq;
using mq::test::Width;

namespace {

/// Brute force: the scalar watertight test on every triangle; the smallest t wins, then the smallest prim id.
Hit brute_force(const Mesh& mesh, const Ray& ray) {
  Hit best;
  const detail::WatertightRay w = detail::make_watertight_ray(ray);
  if (!w.valid) return best;
  for (std::size_t p = 0; p < mesh.triangle_count(); ++p) {
    if (!mesh.is_finite_triangle(p)) continue;
    const Triangle tri = mesh.triangle(p);
    detail::TriangleHitT h;
    if (!detail::intersect_watertight(w, tri.v0, tri.v1, tri.v2, w.tmax, h)) continue;
    if (h.t < best.t || (h.t == best.t && p < best.prim)) best = {h.t, static_cast<std::uint32_t>(p), h.u, h.v};
  }
  return best;
}

bool same_bits(float a, float b) { return std::bit_cast<std::uint32_t>(a) == std::bit_cast<std::uint32_t>(b); }

/// Bitwise equality of two hits (a miss equals a miss).
bool same_hit(const Hit& a, const Hit& b) {
  if (a.prim != b.prim) return false;
  if (a.prim == invalid_prim) return a.t == inf && b.t == inf;
  return same_bits(a.t, b.t) && same_bits(a.u, b.u) && same_bits(a.v, b.v);
}

template <int W>
Scene build_bvh(const Mesh& mesh) {
  BuildOptions o;
  o.structure = Structure::bvh;
  o.width = W;
  return Scene::build(mesh, o);
}

template <int W>
const detail::BvhScene<W>& bvh_of(const Scene& s) {
  return dynamic_cast<const detail::BvhScene<W>&>(s.impl());
}

struct Expect {
  bool all_hit = false;  ///< every ray must hit (rays from inside a closed mesh)
};

/// Checks every kernel against the brute-force answers, ray by ray. Returns the brute-force hits.
template <int W>
std::vector<Hit> check_all_kernels(const Scene& scene, const std::vector<Ray>& rays, Expect expect = {}) {
  const auto& bvh = bvh_of<W>(scene);
  const Scene naive = Scene::build(scene.mesh(), BuildOptions{.structure = Structure::naive});
  std::vector<Hit> ref(rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i) ref[i] = brute_force(scene.mesh(), rays[i]);

  auto report = [&](const char* kernel, std::size_t i, const Hit& got) {
    const Ray& r = rays[i];
    INFO(std::string(kernel) << " ray " << i << " o=(" << r.origin.x << "," << r.origin.y << "," << r.origin.z << ") d=("
                << r.direction.x << "," << r.direction.y << "," << r.direction.z << ") [" << r.tmin << ","
                << r.tmax << "] expected prim " << ref[i].prim << " t " << ref[i].t << " got prim " << got.prim
                << " t " << got.t);
    CHECK(same_hit(got, ref[i]));
  };

  std::size_t misses = 0;
  int failures = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    if (!ref[i].is_hit()) ++misses;
    const Hit h = bvh.intersect(rays[i]);
    if (!same_hit(h, ref[i]) && failures++ < 5) report("single", i, h);
    const Hit hr = bvh.intersect_reference(rays[i]);
    if (!same_hit(hr, ref[i]) && failures++ < 5) report("intersect_reference", i, hr);
    const Hit hn = naive.intersect(rays[i]);
    if (!same_hit(hn, ref[i]) && failures++ < 5) report("naive scene", i, hn);
    if (bvh.occluded(rays[i]) != ref[i].is_hit() && failures++ < 5) report("occluded single", i, h);
  }
  if (expect.all_hit) CHECK(misses == 0);

  for (Kernel k : {Kernel::single, Kernel::packet8, Kernel::packet16, Kernel::automatic}) {
    for (int threads : {1, 2}) {
      std::vector<Hit> hits(rays.size());
      std::vector<std::uint8_t> occ(rays.size(), 7);
      const QueryOptions q{k, threads};
      scene.intersect(rays, hits, q);
      scene.occluded(rays, occ, q);
      for (std::size_t i = 0; i < rays.size(); ++i) {
        if (!same_hit(hits[i], ref[i]) && failures++ < 5) report(to_string(k), i, hits[i]);
        if (occ[i] != (ref[i].is_hit() ? 1 : 0) && failures++ < 5) report("occluded batch", i, hits[i]);
      }
    }
  }
  // The interleaved single-ray batch kernel, which the batch calls pick for large trees only: directly, with 1..4
  // rays in flight. Each ray is answered either by it or by the per-ray kernel it hands the ray to (`slow`).
  auto interleaved = [&]<int K>(std::integral_constant<int, K>) {
    std::vector<Hit> hits(rays.size(), Hit{0.0f, 7, 0.0f, 0.0f}), occ(rays.size(), Hit{0.0f, 7, 0.0f, 0.0f});
    std::vector<int> answers(rays.size(), 0), occ_answers(rays.size(), 0);
    detail::trace_interleaved<W, false, K>(
        bvh.arrays(), rays.data(), 0, rays.size(), [&](std::size_t i, const Hit& h) { hits[i] = h, ++answers[i]; },
        [&](std::size_t i) { hits[i] = bvh.intersect(rays[i]), ++answers[i]; });
    detail::trace_interleaved<W, true, K>(
        bvh.arrays(), rays.data(), 0, rays.size(), [&](std::size_t i, const Hit& h) { occ[i] = h, ++occ_answers[i]; },
        [&](std::size_t i) { occ[i].prim = bvh.occluded(rays[i]) ? 0 : invalid_prim, ++occ_answers[i]; });
    for (std::size_t i = 0; i < rays.size(); ++i) {
      CHECK(answers[i] == 1);  // every ray answered exactly once
      CHECK(occ_answers[i] == 1);
      if (!same_hit(hits[i], ref[i]) && failures++ < 5) report("interleaved", i, hits[i]);
      if (occ[i].is_hit() != ref[i].is_hit() && failures++ < 5) report("occluded interleaved", i, occ[i]);
    }
  };
  interleaved(std::integral_constant<int, 1>{});
  // The one-at-a-time batch kernel (ray_batch1.hpp), directly: the batch calls use it for small trees or
  // coherent rays, so a given scene may not reach it through them.
  {
    std::vector<Hit> hits(rays.size(), Hit{0.0f, 7, 0.0f, 0.0f}), occ(rays.size(), Hit{0.0f, 7, 0.0f, 0.0f});
    std::vector<int> answers(rays.size(), 0), occ_answers(rays.size(), 0);
    detail::trace_batch1<W, false>(
        bvh.arrays(), rays.data(), 0, rays.size(), [&](std::size_t i, const Hit& h) { hits[i] = h, ++answers[i]; },
        [&](std::size_t i) { hits[i] = bvh.intersect(rays[i]), ++answers[i]; });
    detail::trace_batch1<W, true>(
        bvh.arrays(), rays.data(), 0, rays.size(), [&](std::size_t i, const Hit& h) { occ[i] = h, ++occ_answers[i]; },
        [&](std::size_t i) { occ[i].prim = bvh.occluded(rays[i]) ? 0 : invalid_prim, ++occ_answers[i]; });
    for (std::size_t i = 0; i < rays.size(); ++i) {
      CHECK(answers[i] == 1);
      CHECK(occ_answers[i] == 1);
      if (!same_hit(hits[i], ref[i]) && failures++ < 5) report("batch1", i, hits[i]);
      if (occ[i].is_hit() != ref[i].is_hit() && failures++ < 5) report("occluded batch1", i, occ[i]);
    }
  }
  interleaved(std::integral_constant<int, 2>{});
  interleaved(std::integral_constant<int, 4>{});
  CHECK(failures == 0);
  return ref;
}

/// Rays from `inside` aimed exactly at every vertex and at points on every edge of `mesh`.
std::vector<Ray> aimed_rays(const Mesh& mesh, Vec3 inside) {
  std::vector<Ray> rays;
  for (const Vec3& p : mesh.positions()) rays.push_back({inside, p - inside});
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    const Triangle tri = mesh.triangle(t);
    const Vec3 c[3] = {tri.v0, tri.v1, tri.v2};
    for (int e = 0; e < 3; ++e)
      for (float s : {0.5f, 0.25f, 1.0f / 3.0f}) rays.push_back({inside, c[e] + (c[(e + 1) % 3] - c[e]) * s - inside});
  }
  return rays;
}

/// Camera rays from `eye` towards `target` in 4x4 pixel tiles (16 consecutive rays = one tile), as renderers and
/// the bench issue them: the packets the coherent traversal takes. A wide field of view lets tiles straddle the
/// direction's dominant-axis boundaries when the view is diagonal (their rays then differ in axis permutation).
std::vector<Ray> tiled_camera(Vec3 eye, Vec3 target, int size, float half_fov, float tmax = inf) {
  const Vec3 view = (target - eye) * (1.0f / length(target - eye));
  Vec3 right = cross(view, Vec3{0, 1, 0});
  right = right * (1.0f / length(right));
  const Vec3 up = cross(right, view);
  std::vector<Ray> rays;
  for (int ty = 0; ty < size; ty += 4)
    for (int tx = 0; tx < size; tx += 4)
      for (int y = ty; y < ty + 4; ++y)
        for (int x = tx; x < tx + 4; ++x) {
          const float sx = (2.0f * (x + 0.5f) / size - 1.0f) * half_fov;
          const float sy = (1.0f - 2.0f * (y + 0.5f) / size) * half_fov;
          rays.push_back({eye, view + right * sx + up * sy, 0.0f, tmax});
        }
  return rays;
}

}  // namespace

TEST_CASE_TEMPLATE("ray kernels: coherent camera tiles (frustum-ordered packet traversal)", T, Width<4>, Width<8>) {
  // Closed perturbed spheres near and far from the origin, looked at along an axis and diagonally (tiles whose
  // rays differ in dominant axis or octant take the general packet path), with a tmax cutting through the mesh.
  for (const Vec3 center : {Vec3{0, 0, 0}, Vec3{1e5f, -2e4f, 3e4f}}) {
    CAPTURE(center.x);
    const Mesh mesh = test::sphere(40, 64, 1.0f, center, 0.1f, 5);
    const Scene scene = build_bvh<T::value>(mesh);
    for (const Vec3 eye : {Vec3{0.1f, 0.2f, 4.0f}, Vec3{3.0f, 2.9f, 0.3f}, Vec3{-2.0f, 2.0f, -2.0f}}) {
      check_all_kernels<T::value>(scene, tiled_camera(center + eye, center, 32, 0.45f));
      check_all_kernels<T::value>(scene, tiled_camera(center + eye, center, 32, 0.45f, length(eye)));
    }
    // The eye inside the closed mesh: every ray hits.
    check_all_kernels<T::value>(scene,
                                tiled_camera(center + Vec3{0.1f, 0.0f, 0.2f}, center + Vec3{1, 1, 1}, 32, 1.2f),
                                {.all_hit = true});
  }
  // A random soup: many overlapping leaves per tile.
  const Mesh soup = test::random_soup(4, 3000);
  const Aabb box = test::bounds(soup);
  const Vec3 c = (box.lo + box.hi) * 0.5f, e = box.extent();
  check_all_kernels<T::value>(build_bvh<T::value>(soup), tiled_camera(c + e * 1.5f, c, 48, 0.4f));
}

TEST_CASE_TEMPLATE("ray kernels: coherent tiles whose rays part ways (one or two rays left in a subtree)", T,
                   Width<4>, Width<8>) {
  // A finely tessellated sphere seen through a coarse image: the 16 rays of a tile land triangles apart, so most
  // subtrees below the top levels are entered by one or two rays of the packet, which the closest-hit coherent
  // traversal keeps in the packet (no switch to single rays).
  const Mesh mesh = test::sphere(120, 192, 1.0f, {}, 0.05f, 11);
  const Scene scene = build_bvh<T::value>(mesh);
  for (const Vec3 eye : {Vec3{0.1f, 0.2f, 4.0f}, Vec3{2.5f, -2.4f, 1.0f}}) {
    check_all_kernels<T::value>(scene, tiled_camera(eye, {}, 16, 0.3f));
    check_all_kernels<T::value>(scene, tiled_camera(eye, {}, 16, 0.3f, length(eye)));
  }
}

TEST_CASE_TEMPLATE("ray kernels: random and camera rays on random soups", T, Width<4>, Width<8>) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const Mesh mesh = test::random_soup(seed, 1500 * seed);
    const Scene scene = build_bvh<T::value>(mesh);
    const Aabb box = test::bounds(mesh);
    check_all_kernels<T::value>(scene, test::random_rays(seed, 1500, box));
    check_all_kernels<T::value>(scene, test::camera_rays(box, 48, 32));
  }
}

TEST_CASE_TEMPLATE("ray kernels: closed spheres, rays at vertices and edges never slip through", T, Width<4>, Width<8>) {
  struct Case {
    float radius;
    Vec3 center;
  };
  const Case cases[] = {{1.0f, {}},        {1e-3f, {}},
                        {1e3f, {}},        {1.0f, {1e5f, 1e5f, 1e5f}},
                        {10.0f, {148376.0f, 1234.0f, -223423.0f}}};
  for (const Case& c : cases) {
    CAPTURE(c.radius);
    CAPTURE(c.center.x);
    const Mesh mesh = test::sphere(12, 20, c.radius, c.center, 0.1f, 7);
    const Scene scene = build_bvh<T::value>(mesh);
    check_all_kernels<T::value>(scene, aimed_rays(mesh, c.center), {.all_hit = true});
    // Random directions from the centre and from random inside points.
    test::Rng rng(11);
    std::vector<Ray> rays;
    for (int i = 0; i < 600; ++i) {
      const Vec3 o = c.center + rng.direction() * (0.3f * c.radius * static_cast<float>(rng.uniform()));
      rays.push_back({i % 2 ? c.center : o, rng.direction()});
    }
    check_all_kernels<T::value>(scene, rays, {.all_hit = true});
  }
}

TEST_CASE_TEMPLATE("ray kernels: axis-parallel rays through grid vertices and edges", T, Width<4>, Width<8>) {
  // Vertices at integer coordinates: rays with zero direction components pass exactly through vertices, edges
  // and box planes (the robust box-test form).
  const Mesh mesh = test::grid(8, 8, 8.0f);
  const Scene scene = build_bvh<T::value>(mesh);
  std::vector<Ray> rays;
  for (int y = 0; y <= 16; ++y)
    for (int x = 0; x <= 16; ++x) {
      const Vec3 o{0.5f * static_cast<float>(x), 0.5f * static_cast<float>(y), 1.0f};
      rays.push_back({o, {0.0f, 0.0f, -1.0f}});
      rays.push_back({o, {0.0f, 0.0f, -2.5f}, 0.0f, 0.3f});  // the plane is at t = 0.4 > tmax: misses
      rays.push_back({{o.x, o.y, 0.0f}, {1.0f, 0.0f, 0.0f}});  // in the plane: coplanar, never hits
    }
  const std::vector<Hit> ref = check_all_kernels<T::value>(scene, rays);
  int interior_hits = 0, interior = 0;
  for (std::size_t i = 0; i < rays.size(); i += 3) {
    const Vec3 o = rays[i].origin;
    if (o.x > 0 && o.x < 8 && o.y > 0 && o.y < 8) {
      ++interior;
      interior_hits += ref[i].is_hit() ? 1 : 0;
    }
  }
  CHECK(interior_hits == interior);
}

TEST_CASE_TEMPLATE("ray kernels: shadow rays from surface points to a light (any hit visits far children first)", T,
                   Width<4>, Width<8>) {
  // Occlusion rays as renderers issue them: from a point on a triangle (lifted along the normal, or exactly on
  // it) to a light, tmax = 1. The any-hit kernels visit the farthest children first; every answer must still
  // equal the brute force, including rays whose origin lies on the triangle (t = 0 hits).
  const Mesh meshes[] = {test::sphere(16, 24, 1.0f, {}, 0.1f, 3), test::random_soup(5, 400, 2.0f)};
  for (const Mesh& mesh : meshes) {
    const Scene scene = build_bvh<T::value>(mesh);
    const Aabb b = test::bounds(mesh);
    const Vec3 e = b.hi - b.lo;
    const Vec3 light{b.lo.x + 0.3f * e.x, b.hi.y + 1.5f * e.y, b.lo.z + 0.6f * e.z};
    test::Rng rng(17);
    std::vector<Ray> rays;
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
      const Triangle tri = mesh.triangle(t);
      float s = static_cast<float>(rng.uniform()), r = static_cast<float>(rng.uniform());
      if (s + r > 1.0f) s = 1.0f - s, r = 1.0f - r;
      const Vec3 p = tri.v0 + (tri.v1 - tri.v0) * s + (tri.v2 - tri.v0) * r;
      Vec3 n = cross(tri.v1 - tri.v0, tri.v2 - tri.v0);
      const float len = length(n);
      if (!(len > 0.0f)) continue;
      n = n * (1.0f / len);
      if (dot(n, light - p) < 0.0f) n = n * -1.0f;
      const Vec3 o = p + n * (1e-4f * length(e));
      rays.push_back({o, light - o, 0.0f, 1.0f});
      rays.push_back({p, light - p, 0.0f, 1.0f});  // on the surface: hits its own triangle at t ~ 0
    }
    check_all_kernels<T::value>(scene, rays);
  }
}

TEST_CASE_TEMPLATE("ray kernels: hits exactly at tmin and tmax, rays starting on the surface", T, Width<4>, Width<8>) {
  const Mesh mesh = test::sphere(16, 24, 1.0f, {}, 0.05f, 3);
  const Scene scene = build_bvh<T::value>(mesh);
  const std::vector<Ray> base = test::camera_rays(test::bounds(mesh), 32, 24);
  std::vector<Hit> first(base.size());
  scene.intersect(base, first, {Kernel::single, 1});
  std::vector<Ray> rays;
  for (std::size_t i = 0; i < base.size(); ++i) {
    if (!first[i].is_hit()) continue;
    Ray r = base[i];
    r.tmax = first[i].t;  // inclusive: still hits at t
    rays.push_back(r);
    r.tmin = first[i].t;  // tmin == tmax == t
    rays.push_back(r);
    r.tmax = std::nextafter(first[i].t, -inf);  // tmin > tmax: never hits
    rays.push_back(r);
    Ray s{r.origin + r.direction * first[i].t, r.direction};  // starting on (near) the surface
    rays.push_back(s);
  }
  const std::vector<Hit> ref = check_all_kernels<T::value>(scene, rays);
  for (std::size_t i = 0; i < rays.size(); i += 4) {
    CHECK(ref[i].is_hit());
    CHECK(ref[i + 1].is_hit());
    CHECK(!ref[i + 2].is_hit());
    CHECK(ref[i].t == rays[i].tmax);
  }
}

TEST_CASE_TEMPLATE("ray kernels: invalid rays miss, also mixed into packets", T, Width<4>, Width<8>) {
  const Mesh mesh = test::sphere(10, 16, 1.0f);
  const Scene scene = build_bvh<T::value>(mesh);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<Ray> rays = test::camera_rays(test::bounds(mesh), 16, 16);
  const std::vector<Ray> good = rays;
  for (std::size_t i = 0; i < rays.size(); i += 3) {
    Ray& r = rays[i];
    switch ((i / 3) % 10) {
      case 0: r.origin.x = nan; break;
      case 1: r.direction.y = nan; break;
      case 2: r.origin.z = inf; break;
      case 3: r.direction.x = -inf; break;
      case 4: r.direction = {0.0f, 0.0f, 0.0f}; break;
      case 5: r.tmin = nan; break;
      case 6: r.tmax = nan; break;
      case 7: r.tmin = 2.0f, r.tmax = 1.0f; break;
      case 8: r.direction = r.direction * 1e-30f; break;  // tiny but valid
      case 9: r.direction = r.direction * 1e-39f; break;  // 1/d overflows: counts as a zero direction
    }
  }
  // Axis-parallel and denormal-component directions (robust box form) inside coherent packets.
  for (std::size_t i = 1; i < rays.size(); i += 7) rays[i].direction.x = (i % 2) ? 0.0f : 1e-41f;
  const std::vector<Hit> ref = check_all_kernels<T::value>(scene, rays);
  for (std::size_t i = 0; i < rays.size(); i += 3)
    if ((i / 3) % 10 != 8) CHECK(!ref[i].is_hit());
}

TEST_CASE_TEMPLATE("ray kernels: negative tmin (hits behind the origin), also mixed into packets", T, Width<4>,
                   Width<8>) {
  // The fast box form assumes tmin >= 0 (its widening is one multiply); a ray with tmin < 0 takes the robust form
  // and must still find hits at negative t, in every kernel. -0 is >= 0 and stays on the fast form.
  const Mesh mesh = test::sphere(12, 18, 1.0f, {}, 0.05f, 5);
  const Scene scene = build_bvh<T::value>(mesh);
  std::vector<Ray> rays = test::camera_rays(test::bounds(mesh), 16, 16);
  const std::vector<Ray> inner = test::random_rays(21, 200, Aabb{{-0.3f, -0.3f, -0.3f}, {0.3f, 0.3f, 0.3f}});
  rays.insert(rays.end(), inner.begin(), inner.end());
  for (std::size_t i = 0; i < rays.size(); ++i) {
    switch (i % 5) {
      case 0: rays[i].tmin = -inf; break;
      case 1: rays[i].tmin = -0.5f; break;
      case 2: rays[i].tmin = -0.0f; break;
      case 3: rays[i].tmin = -1e30f, rays[i].tmax = -1e-3f; break;  // only behind the origin
      default: break;                                                 // tmin = 0
    }
  }
  const std::vector<Hit> ref = check_all_kernels<T::value>(scene, rays);
  std::size_t behind = 0;
  for (const Hit& h : ref) behind += h.is_hit() && h.t < 0.0f;
  CHECK(behind > 0);
}

TEST_CASE_TEMPLATE("ray kernels: huge direction components (denormal 1/d), also mixed into packets", T, Width<4>,
                   Width<8>) {
  // The fast box form folds its widening into rdir * (1 -+ eps), which rounds relatively only for a normal 1/d;
  // a component beyond 2^126 (1/d denormal) takes the robust form. Scaling a whole direction does not move the hit
  // point; scaling one component by 2^127 makes the ray nearly axis-parallel.
  const Mesh mesh = test::sphere(12, 18, 1.0f, {}, 0.05f, 6);
  const Scene scene = build_bvh<T::value>(mesh);
  std::vector<Ray> rays = test::camera_rays(test::bounds(mesh), 16, 16);
  const std::vector<Ray> inner = test::random_rays(22, 200, Aabb{{-0.3f, -0.3f, -0.3f}, {0.3f, 0.3f, 0.3f}});
  rays.insert(rays.end(), inner.begin(), inner.end());
  for (std::size_t i = 0; i < rays.size(); ++i) {
    Vec3& d = rays[i].direction;
    switch (i % 4) {
      case 0: d = d * 0x1p100f; break;                // every |1/d| small but mostly normal
      case 1: d.x = d.x * 0x1p127f; break;            // one component huge: 1/d_x denormal
      case 2: d = Vec3{0x1.fffffep127f, d.y, d.z}; break;  // FLT_MAX
      default: break;
    }
  }
  check_all_kernels<T::value>(scene, rays);
}

TEST_CASE_TEMPLATE("ray kernels: hits near t = FLT_MAX (the watertight T overflows float), also in packets", T,
                   Width<4>, Width<8>) {
  // Directions of ~1e-30 towards triangles ~3e8 away along (1, 1, 1): t ~ 3e38 is finite, but the float
  // T = sz * (...) of the watertight test overflows, so the reference decides in double; every kernel must do the
  // same (the SIMD lanes once took t = +inf for a hit at tmax = +inf and reported the wrong triangle). Rays in
  // 4 x 4 tiles with one octant, so the coherent packet traversal runs too. Triangles beyond 3.4e8 from the
  // origin also overflow the frustum's plane products (a NaN entry bound, which the traversal once dropped at a
  // pop: a farther hit in a few packets).
  const Vec3 o0{9.0e6f, 9.0e6f, 9.0e6f};
  auto run = [&](unsigned seed, float s_lo, float s_span, int triangles, int tiles) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::vector<Vec3> corners;
    for (int k = 0; k < triangles; ++k) {
      const float s = s_lo + s_span * u(rng), jx = 4e6f * (u(rng) - 0.5f), jy = 4e6f * (u(rng) - 0.5f);
      const Vec3 p{o0.x + s + jx, o0.y + s + jy, o0.z + s - jx - jy};
      const float e = 3e6f;
      corners.insert(corners.end(), {Vec3{p.x - e, p.y, p.z + e}, Vec3{p.x + e, p.y - e, p.z}, Vec3{p.x, p.y + e, p.z - e}});
    }
    const Scene scene = build_bvh<T::value>(Mesh::from_soup(corners));
    std::vector<Ray> rays;
    for (int tile = 0; tile < tiles; ++tile) {
      const float bx = 2e6f * (u(rng) - 0.5f), by = 2e6f * (u(rng) - 0.5f);
      for (int i = 0; i < 16; ++i) {
        const Vec3 o{o0.x + bx + 1e5f * float(i % 4), o0.y + by + 1e5f * float(i / 4), o0.z};
        const Vec3 d{1e-30f * (1.0f + 0.01f * u(rng)), 1e-30f * (1.0f + 0.01f * u(rng)), 1e-30f};
        rays.push_back({o, d, 0.0f, inf});
      }
    }
    const std::vector<Hit> ref = check_all_kernels<T::value>(scene, rays);
    std::size_t hits = 0;
    for (const Hit& h : ref) hits += h.is_hit() && std::isfinite(h.t) ? 1 : 0;
    CHECK(hits > rays.size() / 4);  // real hits at t ~ 3e38, not only misses
  };
  run(11, 3.0e8f, 0.39e8f, 120, 24);
  for (unsigned seed = 0; seed < 12; ++seed) run(100 + seed, 3.32e8f, 0.07e8f, 30, 64);
}

TEST_CASE_TEMPLATE("ray kernels: tiny scenes and coincident triangles", T, Width<4>, Width<8>) {
  const Aabb unit{{0, 0, 0}, {1, 1, 1}};
  for (std::size_t n : {0u, 1u, 3u, 7u, 200u}) {
    const Mesh mesh = n == 200 ? test::duplicates(n) : test::random_soup(5, n, 1.0f, {}, 0.5f);
    const Scene scene = build_bvh<T::value>(mesh);
    const Aabb box = n ? test::bounds(mesh) : unit;
    check_all_kernels<T::value>(scene, test::random_rays(9, 300, box));
    check_all_kernels<T::value>(scene, test::camera_rays(box, 16, 16));
  }
}

TEST_CASE("ray kernels: the box test's validity equals the watertight setup's, on special-valued rays") {
  // make_node_ray decides validity with SIMD compares; it must agree with make_watertight_ray(r).valid (which
  // intersect_reference and the naive scene use) on every combination of special components.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<float> values = {0.0f, -0.0f, 1.0f, -2.5f, 1e-30f, 1e-38f, 3e-39f, 2.9e-39f, 1e-41f, -1e-45f,
                                1e30f, 3e38f, inf, -inf, nan};
  // Around 1 / FLT_MAX, where "1/d overflows" and "|d| * FLT_MAX < 1" part ways by a few ulps.
  float m = 1.0f / std::numeric_limits<float>::max();
  for (int k = 0; k < 4; ++k) m = std::nextafter(m, 0.0f);
  for (int k = 0; k < 9; ++k, m = std::nextafter(m, 1.0f)) values.insert(values.end(), {m, -m});
  test::Rng rng(21);
  int checked = 0;
  for (int trial = 0; trial < 40000; ++trial) {
    auto pick = [&] { return values[rng.next_u64() % values.size()]; };
    Ray r{{pick(), pick(), pick()}, {pick(), pick(), pick()}, 0.0f, inf};
    if (trial % 5 == 1) r.tmin = pick();
    if (trial % 7 == 2) r.tmax = pick();
    const bool expected = detail::make_watertight_ray(r).valid;
    CAPTURE(trial);
    CHECK(detail::make_node_ray<8>(r).valid == expected);
    CHECK(detail::make_node_ray<4>(r).valid == expected);
    ++checked;
  }
  CHECK(checked == 40000);
}
