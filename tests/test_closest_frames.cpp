// The oriented slot bounds of closest-point traversal (query/closest_frames.hpp): conservative (every corner under a
// slot inside its oriented box, checked in double), a lower bound of the distance to every triangle under the slot
// (checked against the double reference), the same for any thread count, and answers with them still equal to the
// naive scene's point by point on curved surfaces near which they cull most, at several scales and offsets.
#include <doctest/doctest.h>

#include <algorithm>
#include <cfloat>
#include <memory>
#include <cmath>
#include <cstring>
#include <vector>

#include "build/executor.hpp"
#include "bvh/bvh_scene.hpp"
#include "math/closest_triangle.hpp"
#include "math/dvec3.hpp"
#include "meshquery/meshquery.hpp"
#include "query/closest_frames.hpp"
#include "support/scenes.hpp"
#include "support/width.hpp"

namespace {

using namespace mq;
using namespace mq::detail;
using mq::test::Width;

template <int W>
const BvhScene<W>& bvh_of(const Scene& s) {
  return dynamic_cast<const BvhScene<W>&>(s.impl());
}

/// The real lanes (block, lane) under child reference `ref`.
template <int W>
void lanes_under(const BvhArrays<W>& a, std::uint32_t ref, std::vector<std::pair<std::uint32_t, int>>& out) {
  if (ChildRef::is_empty(ref)) return;
  if (ChildRef::is_leaf(ref)) {
    for (std::uint32_t k = 0; k < ChildRef::block_count(ref); ++k) {
      const std::uint32_t b = ChildRef::first_block(ref) + k;
      for (int i = 0; i < W; ++i)
        if (a.blocks[b].prim[i] != invalid_prim) out.push_back({b, i});
    }
    return;
  }
  for (int i = 0; i < W; ++i) lanes_under<W>(a, a.nodes[ChildRef::node_index(ref)].child[i], out);
}

template <int W>
DVec3 corner(const TriangleBlock<W>& b, int i, int c) {
  if (c == 0) return {b.v0_x[i], b.v0_y[i], b.v0_z[i]};
  if (c == 1) return {b.v1_x[i], b.v1_y[i], b.v1_z[i]};
  return {b.v2_x[i], b.v2_y[i], b.v2_z[i]};
}

Scene build_bvh(const Mesh& mesh, int width) {
  return Scene::build(mesh, BuildOptions{.structure = Structure::bvh, .width = width});
}

}  // namespace

/// Checks that every corner under every slot lies in the slot's oriented box (in double) and the axes are
/// orthonormal to float precision; returns the number of corner-axis checks made.
template <int W>
std::size_t check_conservative(const BvhArrays<W>& a, const ClosestFrames<W>& f) {
  REQUIRE(f.frames.size() == a.nodes.size());
  std::size_t bad = 0, checked = 0;
  for (std::size_t n = 0; n < a.nodes.size(); ++n)
    for (int slot = 0; slot < W; ++slot) {
      const ChildFrames<W>& fr = f.frames[n];
      const std::uint32_t ref = a.nodes[n].child[slot];
      if (ChildRef::is_empty(ref)) {
        for (int k = 0; k < 5; ++k) {
          CHECK(fr.lo[k][slot] == -inf);
          CHECK(fr.hi[k][slot] == inf);
        }
        continue;
      }
      DVec3 ax[5];
      for (int k = 0; k < 3; ++k) ax[k] = {fr.ax[k][0][slot], fr.ax[k][1][slot], fr.ax[k][2][slot]};
      // The turned box's axes, exactly as defined (ChildFrames): (axis_1 +- axis_2) r.
      ax[3] = (ax[1] + ax[2]) * double(frame_turn);
      ax[4] = (ax[2] - ax[1]) * double(frame_turn);
      for (int k = 0; k < 3; ++k) {
        CHECK(std::fabs(dot(ax[k], ax[k]) - 1.0) < 1e-6);
        CHECK(std::fabs(dot(ax[k], ax[(k + 1) % 3])) < 1e-6);
      }
      for (int k = 3; k < 5; ++k) {
        CHECK(std::fabs(dot(ax[k], ax[k]) - 1.0) < 1e-6);
        CHECK(std::fabs(dot(ax[k], ax[0])) < 1e-6);
      }
      CHECK(std::fabs(dot(ax[3], ax[4])) < 1e-6);
      std::vector<std::pair<std::uint32_t, int>> lanes;
      lanes_under<W>(a, ref, lanes);
      for (auto [b, i] : lanes)
        for (int c = 0; c < 3; ++c)
          for (int k = 0; k < 5; ++k) {
            const double t = dot(ax[k], corner(a.blocks[b], i, c));
            ++checked;
            if (!(t >= fr.lo[k][slot] && t <= fr.hi[k][slot])) ++bad;
          }
    }
  CHECK(bad == 0);
  return checked;
}

TEST_CASE_TEMPLATE("closest frames: every corner under a slot lies in its oriented box; axes orthonormal", T, Width<4>,
                   Width<8>) {
  constexpr int W = T::value;
  for (const test::NamedMesh& nm : test::standard_meshes()) {
    CAPTURE(nm.name);
    const Scene s = build_bvh(nm.mesh, W);
    const BvhScene<W>& bvh = bvh_of<W>(s);
    const ClosestFrames<W>* f = bvh.closest_frames();
    REQUIRE(f != nullptr);
    const std::size_t checked = check_conservative<W>(bvh.arrays(), *f);
    CHECK((checked > 0) == (!bvh.arrays().nodes.empty()));
  }
}

TEST_CASE_TEMPLATE("closest frames: blocks not in leaf order (a loaded tree may be laid out so)", T, Width<4>, Width<8>) {
  // The same tree with every leaf's blocks moved, alternately to the front and to the back of the block array, so
  // no subtree's blocks are contiguous: the frames take the subtree walk instead of the block range, and must still
  // be conservative, and answers still equal the naive scene's.
  constexpr int W = T::value;
  const Mesh mesh = test::sphere(50, 70, 1.5f, {0.5f, 2.0f, -1.0f}, 0.03f, 3);
  const Scene built = build_bvh(mesh, W);
  const BvhArrays<W>& a = bvh_of<W>(built).arrays();
  struct Owned {
    std::vector<WideNode<W>> nodes;
    std::vector<TriangleBlock<W>> blocks;
  };
  auto own = std::make_shared<Owned>();
  own->nodes.assign(a.nodes.begin(), a.nodes.end());
  std::vector<std::pair<std::size_t, int>> leaves;  // (node, lane) in block order
  for (std::size_t n = 0; n < own->nodes.size(); ++n)
    for (int i = 0; i < W; ++i)
      if (ChildRef::is_leaf(own->nodes[n].child[i])) leaves.push_back({n, i});
  std::sort(leaves.begin(), leaves.end(), [&](auto x, auto y) {
    return ChildRef::first_block(own->nodes[x.first].child[x.second]) <
           ChildRef::first_block(own->nodes[y.first].child[y.second]);
  });
  std::vector<std::pair<std::size_t, int>> order;  // even leaves first, then odd leaves reversed
  for (std::size_t k = 0; k < leaves.size(); k += 2) order.push_back(leaves[k]);
  for (std::size_t k = leaves.size() % 2 == 0 ? leaves.size() - 1 : leaves.size() - 2; k < leaves.size(); k -= 2)
    order.push_back(leaves[k]);
  REQUIRE(order.size() == leaves.size());
  for (auto [n, i] : order) {
    const std::uint32_t r = own->nodes[n].child[i];
    const std::uint32_t first = std::uint32_t(own->blocks.size());
    for (std::uint32_t k = 0; k < ChildRef::block_count(r); ++k)
      own->blocks.push_back(a.blocks[ChildRef::first_block(r) + k]);
    own->nodes[n].child[i] = ChildRef::make_leaf(first, ChildRef::block_count(r));
  }
  BvhArrays<W> moved;
  moved.nodes = own->nodes;
  moved.blocks = own->blocks;
  moved.owner = own;
  moved.options = a.options;
  const Scene scattered(std::make_shared<const BvhScene<W>>(mesh, moved));
  const BvhScene<W>& bvh = bvh_of<W>(scattered);
  REQUIRE(bvh.closest_frames() != nullptr);
  CHECK(check_conservative<W>(bvh.arrays(), *bvh.closest_frames()) > 0);
  const Scene naive = Scene::build(mesh, BuildOptions{.structure = Structure::naive});
  const std::vector<Vec3> pts = test::random_points(11, 300, test::bounds(mesh), 0.1f);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    CAPTURE(i);
    const ClosestPoint got = scattered.closest_point(pts[i]), want = naive.closest_point(pts[i]);
    CHECK(got.prim == want.prim);
    CHECK(got.distance == want.distance);
  }
}

TEST_CASE_TEMPLATE("closest frames: the frame distance bounds every triangle's distance under the slot", T, Width<4>,
                   Width<8>) {
  constexpr int W = T::value;
  std::uint64_t seed = 7;
  for (const test::NamedMesh& nm : test::standard_meshes()) {
    CAPTURE(nm.name);
    const Scene s = build_bvh(nm.mesh, W);
    const BvhScene<W>& bvh = bvh_of<W>(s);
    const BvhArrays<W>& a = bvh.arrays();
    if (a.nodes.empty()) continue;
    const ClosestFrames<W>& f = *bvh.closest_frames();
    // The tree's coordinate magnitude (the root's child boxes).
    float box = 0.0f;
    for (int i = 0; i < W; ++i)
      if (!ChildRef::is_empty(a.nodes[0].child[i]))
        box = std::fmax(box, std::fmax(std::fmax(std::fabs(a.nodes[0].lo_x[i]), std::fabs(a.nodes[0].hi_x[i])),
                                       std::fmax(std::fmax(std::fabs(a.nodes[0].lo_y[i]), std::fabs(a.nodes[0].hi_y[i])),
                                                 std::fmax(std::fabs(a.nodes[0].lo_z[i]), std::fabs(a.nodes[0].hi_z[i])))));
    Aabb bb = test::bounds(nm.mesh);
    const std::vector<Vec3> pts = test::random_points(seed++, 12, bb);
    std::size_t bad = 0;
    for (std::size_t n = 0; n < a.nodes.size(); ++n)
      for (int slot = 0; slot < W; ++slot) {
        std::vector<std::pair<std::uint32_t, int>> lanes;
        lanes_under<W>(a, a.nodes[n].child[slot], lanes);
        if (lanes.empty()) continue;
        for (const Vec3& p : pts) {
          const double m = std::fmax(std::fmax(std::fabs(p.x), std::fabs(p.y)), std::fmax(std::fabs(p.z), box));
          const double tol = 16.0 * FLT_EPSILON * m;  // the bound's documented float error is below 8 ulp of m
          alignas(64) float d2[W];
          simd::store<W>(d2, point_frames_distance2<W>(f.frames[n], p));
          double best = INFINITY;
          for (auto [b, i] : lanes) {
            const TriangleBlock<W>& blk = a.blocks[b];
            best = std::fmin(best, closest_point_on_triangle_d(DVec3(p), corner(blk, i, 0), corner(blk, i, 1),
                                                               corner(blk, i, 2)).dist2);
          }
          if (!(std::sqrt(double(d2[slot])) <= std::sqrt(best) + tol)) ++bad;
        }
      }
    CHECK(bad == 0);
  }
}

TEST_CASE_TEMPLATE("closest frames: bitwise the same for any thread count", T, Width<4>, Width<8>) {
  constexpr int W = T::value;
  const Mesh mesh = test::sphere(60, 90, 2.0f, {3, -1, 0.5f}, 0.05f);
  const Scene s = build_bvh(mesh, W);
  const BvhArrays<W>& a = bvh_of<W>(s).arrays();
  ClosestFrames<W> one, all;
  with_threads(1, [&] { one = compute_closest_frames<W>(a.nodes, a.blocks); });
  with_threads(0, [&] { all = compute_closest_frames<W>(a.nodes, a.blocks); });
  REQUIRE(one.frames.size() == all.frames.size());
  CHECK(std::memcmp(one.frames.data(), all.frames.data(), one.frames.size() * sizeof(ChildFrames<W>)) == 0);
}

TEST_CASE_TEMPLATE("closest frames: curved surfaces, points just off them, at several scales, equal naive", T,
                   Width<4>, Width<8>) {
  constexpr int W = T::value;
  for (const float scale : {1e-3f, 1.0f, 1e3f}) {
    for (const float offset : {0.0f, 1e4f}) {
      CAPTURE(scale);
      CAPTURE(offset);
      const Mesh mesh = test::sphere(40, 64, scale, {offset, -0.5f * offset, 0.25f * offset}, 0.02f, 5);
      const Scene naive = Scene::build(mesh, BuildOptions{.structure = Structure::naive});
      const Scene bvh = build_bvh(mesh, W);
      // Points along the normal of random triangles, from on the surface to well away, on both sides.
      test::Rng rng(std::uint64_t(scale * 1000) + std::uint64_t(offset) + W);
      std::vector<Vec3> pts;
      for (int k = 0; k < 400; ++k) {
        const Triangle t = mesh.triangle(rng.below(mesh.triangle_count()));
        const Vec3 c = (t.v0 + t.v1 * 2.0f + t.v2 * 3.0f) * (1.0f / 6.0f);
        const Vec3 nrm = cross(t.v1 - t.v0, t.v2 - t.v0);
        const float len = length(nrm);
        const float lift[] = {0.0f, 1e-6f, -1e-6f, 1e-3f, -1e-3f, 0.1f, -0.3f, 2.0f};
        pts.push_back(c + nrm * (lift[k % 8] * scale / len));
      }
      std::vector<ClosestPoint> batch(pts.size());
      bvh.closest_points(pts, batch);
      for (std::size_t i = 0; i < pts.size(); ++i) {
        CAPTURE(i);
        const ClosestPoint want = naive.closest_point(pts[i]);
        for (const ClosestPoint& got : {bvh.closest_point(pts[i]), batch[i]}) {
          CHECK(got.prim == want.prim);
          CHECK(got.distance == want.distance);
          CHECK(got.point == want.point);
          CHECK(got.u == want.u);
          CHECK(got.v == want.v);
        }
      }
    }
  }
}
