// The W-lane watertight block test (engine/src/query/watertight_simd.hpp, intersect_block) against the scalar
// reference (math/watertight.hpp, intersect_watertight), lane by lane and bitwise (hit or not, t, u, v), on the
// hard cases: rays aimed exactly at shared vertices and edges, huge offsets, tiny and huge scales, degenerate
// triangles. Also the fast form (Careful = false: certain lanes decided, the others reported) and any hit.
#include <doctest/doctest.h>

#include <bit>
#include <cstdint>
#include <vector>

#include "bvh/triangle_block.hpp"
#include "math/watertight.hpp"
#include "query/watertight_simd.hpp"
#include "support/scenes.hpp"
#include "support/width.hpp"

using namespace mq;
using mq::test::Width;

namespace {

bool same_bits(float a, float b) { return std::bit_cast<std::uint32_t>(a) == std::bit_cast<std::uint32_t>(b); }

/// The mesh's triangles in blocks of W (padding lanes as the builder makes them: invalid prim, lane 0's vertices).
template <int W>
std::vector<detail::TriangleBlock<W>> blocks_of(const Mesh& mesh) {
  std::vector<detail::TriangleBlock<W>> out((mesh.triangle_count() + W - 1) / W);
  for (std::size_t b = 0; b < out.size(); ++b)
    for (int i = 0; i < W; ++i) {
      const std::size_t p = b * W + i;
      const bool pad = p >= mesh.triangle_count();
      const Triangle t = mesh.triangle(pad ? b * W : p);
      const Vec3 v[3] = {t.v0, t.v1, t.v2};
      float* lanes[3][3] = {{out[b].v0_x, out[b].v0_y, out[b].v0_z},
                            {out[b].v1_x, out[b].v1_y, out[b].v1_z},
                            {out[b].v2_x, out[b].v2_y, out[b].v2_z}};
      for (int k = 0; k < 3; ++k) lanes[k][0][i] = v[k].x, lanes[k][1][i] = v[k].y, lanes[k][2][i] = v[k].z;
      out[b].prim[i] = pad ? invalid_prim : static_cast<std::uint32_t>(p);
    }
  return out;
}

/// Every ray against every block, each lane compared with the scalar reference. Returns the hits seen.
template <int W>
int check_blocks(const Mesh& mesh, const std::vector<Ray>& rays) {
  const auto blocks = blocks_of<W>(mesh);
  int hits = 0, failures = 0;
  for (const Ray& ray : rays) {
    const detail::WatertightRay w = detail::make_watertight_ray(ray);
    if (!w.valid) continue;
    const detail::WatertightRayV<W> v(w);
    for (const auto& block : blocks) {
      const detail::BlockHits<W> careful = detail::intersect_block<W, false, true>(v, block, w.tmax);
      const detail::BlockHits<W> fast = detail::intersect_block<W, false, false>(v, block, w.tmax);
      const detail::BlockHits<W> any = detail::intersect_block<W, true, true>(v, block, w.tmax);
      std::uint32_t expected = 0;
      for (int i = 0; i < W; ++i) {
        if (block.prim[i] == invalid_prim) continue;
        const Triangle t = mesh.triangle(block.prim[i]);
        detail::TriangleHitT h;
        if (!detail::intersect_watertight(w, t.v0, t.v1, t.v2, w.tmax, h)) continue;
        expected |= 1u << i;
        const bool same = same_bits(detail::simd::lane<W>(careful.t, i), h.t) && same_bits(careful.u(i), h.u) &&
                          same_bits(careful.v(i), h.v);
        if (!same && failures++ < 5) CHECK_MESSAGE(same, "lane " << i << " prim " << block.prim[i] << " t " << h.t);
        if (!((fast.uncertain >> i) & 1u)) {
          const bool fast_same = same_bits(detail::simd::lane<W>(fast.t, i), h.t);
          if (!fast_same && failures++ < 5) CHECK_MESSAGE(fast_same, "fast lane " << i << " t " << h.t);
        }
      }
      hits += detail::simd::popcount(expected);
      if (careful.mask != expected && failures++ < 5) CHECK(careful.mask == expected);
      if ((fast.mask & ~fast.uncertain) != (expected & ~fast.uncertain) && failures++ < 5)
        CHECK((fast.mask & ~fast.uncertain) == (expected & ~fast.uncertain));
      if ((fast.mask & fast.uncertain) != 0 && failures++ < 5) CHECK((fast.mask & fast.uncertain) == 0);
      if ((any.mask != 0) != (expected != 0) && failures++ < 5) CHECK((any.mask != 0) == (expected != 0));
    }
  }
  CHECK(failures == 0);
  return hits;
}

/// Rays from `from` aimed exactly at every vertex and at points on every edge of `mesh`.
std::vector<Ray> aimed_at(const Mesh& mesh, Vec3 from) {
  std::vector<Ray> rays;
  for (const Vec3& p : mesh.positions()) rays.push_back({from, p - from});
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    const Triangle tri = mesh.triangle(t);
    const Vec3 c[3] = {tri.v0, tri.v1, tri.v2};
    for (int e = 0; e < 3; ++e) rays.push_back({from, c[e] + (c[(e + 1) % 3] - c[e]) * 0.5f - from});
  }
  return rays;
}

}  // namespace

TEST_CASE_TEMPLATE("watertight block test: lane by lane the scalar reference on vertices, edges, offsets", T, Width<4>,
                   Width<8>) {
  struct Case {
    float scale;
    Vec3 offset;
  };
  const Case cases[] = {{1.0f, {}}, {1e-3f, {}}, {1e3f, {}}, {1.0f, {1e5f, -1e5f, 1e5f}}, {4.0f, {2e5f, 3.0f, -7e4f}}};
  for (const Case& c : cases) {
    CAPTURE(c.scale);
    CAPTURE(c.offset.x);
    // A grid (shared vertices and edges, rays through them hit both neighbours) and a perturbed sphere.
    const Mesh grid = test::grid(4, 4, 4.0f * c.scale, c.offset);
    const Vec3 above = c.offset + Vec3{1.3f * c.scale, 2.1f * c.scale, 3.0f * c.scale};
    CHECK(check_blocks<T::value>(grid, aimed_at(grid, above)) > 0);
    const Mesh ball = test::sphere(6, 8, c.scale, c.offset, 0.1f, 5);
    CHECK(check_blocks<T::value>(ball, aimed_at(ball, c.offset)) > 0);
    // Random rays through the sphere's box.
    test::Rng rng(3);
    std::vector<Ray> rays;
    for (int i = 0; i < 200; ++i) rays.push_back({rng.point_in(test::bounds(ball)), rng.direction()});
    check_blocks<T::value>(ball, rays);
  }
}

TEST_CASE_TEMPLATE("watertight block test: degenerate triangles and rays in their plane", T, Width<4>, Width<8>) {
  // Coincident vertices, collinear vertices, a normal triangle; rays along the plane and through the vertices.
  const std::vector<Vec3> pos = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 0, 0}, {1, 1, 0}};
  const std::vector<std::uint32_t> idx = {0, 1, 2, 0, 0, 1, 0, 1, 3, 1, 4, 2, 2, 2, 2};
  const Mesh mesh = Mesh::from_indexed(pos, idx);
  std::vector<Ray> rays = aimed_at(mesh, {0.25f, 0.25f, 1.0f});
  for (const Vec3& p : pos) {
    rays.push_back({p + Vec3{-1, 0, 0}, {1, 0, 0}});  // in the plane
    rays.push_back({p + Vec3{0, 0, 1}, {0, 0, -1}});  // axis-parallel through a vertex
  }
  check_blocks<T::value>(mesh, rays);
}
