// BVH construction: structural invariants of the W-wide tree on many scenes, determinism across thread counts and
// runs, degenerate inputs, options, and stats.
#include <doctest/doctest.h>

#include <algorithm>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "bvh/bvh_scene.hpp"
#include "support/scenes.hpp"
#include "support/width.hpp"

using namespace mq;
using mq::test::Width;
using detail::BvhScene;
using detail::ChildRef;
using detail::TriangleBlock;
using detail::WideNode;

namespace {

template <int W>
std::shared_ptr<const BvhScene<W>> build_bvh(const Mesh& mesh, BuildOptions o = {}) {
  o.structure = Structure::bvh;
  o.width = W;
  return BvhScene<W>::build(mesh, o);
}

bool contains(const Aabb& box, Vec3 p) {
  return box.lo.x <= p.x && p.x <= box.hi.x && box.lo.y <= p.y && p.y <= box.hi.y && box.lo.z <= p.z &&
         p.z <= box.hi.z;
}
bool contains(const Aabb& outer, const Aabb& inner) { return contains(outer, inner.lo) && contains(outer, inner.hi); }

template <int W>
Aabb lane_box(const WideNode<W>& n, int i) {
  return {{n.lo_x[i], n.lo_y[i], n.lo_z[i]}, {n.hi_x[i], n.hi_y[i], n.hi_z[i]}};
}

/// Walks the tree checking every structural invariant; records how often each prim, node and block is reached.
template <int W>
struct Checker {
  const Mesh& mesh;
  const detail::BvhArrays<W>& a;
  int max_leaf_size;
  std::vector<int> prim_seen, node_seen, block_seen;
  int depth = 0;

  Checker(const Mesh& m, const detail::BvhArrays<W>& arrays, int leaf)
      : mesh(m), a(arrays), max_leaf_size(leaf), prim_seen(m.triangle_count()), node_seen(arrays.nodes.size()),
        block_seen(arrays.blocks.size()) {}

  /// Returns the union of the subtree's triangle boxes; every lane's box must equal its subtree's union exactly
  /// (the builder's bounds are the corners' float min/max, also when a split was planned from a sample).
  Aabb node(std::uint32_t index, int level) {
    Aabb all;
    REQUIRE(index < a.nodes.size());
    ++node_seen[index];
    depth = std::max(depth, level);
    REQUIRE(level < 200);
    const WideNode<W>& n = a.nodes[index];
    int used = 0;
    for (int i = 0; i < W; ++i) {
      const std::uint32_t ref = n.child[i];
      const Aabb box = lane_box(n, i);
      if (ChildRef::is_empty(ref)) {
        CHECK(n.lo_x[i] == inf);
        CHECK(n.lo_y[i] == inf);
        CHECK(n.lo_z[i] == inf);
        CHECK(n.hi_x[i] == -inf);
        CHECK(n.hi_y[i] == -inf);
        CHECK(n.hi_z[i] == -inf);
        continue;
      }
      ++used;
      REQUIRE_FALSE(box.is_empty());
      Aabb sub;
      if (ChildRef::is_inner(ref)) {
        const WideNode<W>& c = a.nodes[ChildRef::node_index(ref)];
        for (int j = 0; j < W; ++j)
          if (!ChildRef::is_empty(c.child[j])) CHECK(contains(box, lane_box(c, j)));  // parent contains children
        sub = node(ChildRef::node_index(ref), level + 1);
      } else {
        sub = leaf(ref, box);
      }
      CHECK_MESSAGE((sub.lo == box.lo && sub.hi == box.hi), "node ", index, " lane ", i, ": box not tight");
      all.grow(sub);
    }
    // Lanes are filled from lane 0; only a single-leaf root may have one child.
    CHECK(used >= (index == 0 ? 1 : 2));
    for (int i = 0; i < used; ++i) CHECK_FALSE(ChildRef::is_empty(n.child[i]));
    return all;
  }

  Aabb leaf(std::uint32_t ref, const Aabb& box) {
    Aabb all;
    const std::uint32_t first = ChildRef::first_block(ref), count = ChildRef::block_count(ref);
    REQUIRE(count >= 1);
    REQUIRE(count <= ChildRef::max_leaf_blocks);
    REQUIRE(first + count <= a.blocks.size());
    int tris = 0;
    for (std::uint32_t b = first; b < first + count; ++b) {
      ++block_seen[b];
      const TriangleBlock<W>& blk = a.blocks[b];
      REQUIRE(blk.prim[0] != invalid_prim);  // no empty block
      for (int l = 0; l < W; ++l) {
        const Vec3 v0{blk.v0_x[l], blk.v0_y[l], blk.v0_z[l]}, v1{blk.v1_x[l], blk.v1_y[l], blk.v1_z[l]},
            v2{blk.v2_x[l], blk.v2_y[l], blk.v2_z[l]};
        if (blk.prim[l] == invalid_prim) {
          // Padding: only at the end of the leaf's last block, a copy of lane 0.
          CHECK(b == first + count - 1);
          CHECK((v0 == Vec3{blk.v0_x[0], blk.v0_y[0], blk.v0_z[0]}));
          CHECK((v1 == Vec3{blk.v1_x[0], blk.v1_y[0], blk.v1_z[0]}));
          CHECK((v2 == Vec3{blk.v2_x[0], blk.v2_y[0], blk.v2_z[0]}));
          if (l + 1 < W) CHECK(blk.prim[l + 1] == invalid_prim);
          continue;
        }
        ++tris;
        REQUIRE(blk.prim[l] < mesh.triangle_count());
        ++prim_seen[blk.prim[l]];
        const Triangle t = mesh.triangle(blk.prim[l]);  // the mesh's exact vertices
        CHECK((t.v0 == v0 && t.v1 == v1 && t.v2 == v2));
        CHECK((contains(box, v0) && contains(box, v1) && contains(box, v2)));  // the box contains its triangles
        all.grow(v0), all.grow(v1), all.grow(v2);
      }
    }
    CHECK(tris <= max_leaf_size);
    CHECK(static_cast<std::uint32_t>((tris + W - 1) / W) == count);
    return all;
  }
};

template <int W>
void check_tree(const Mesh& mesh, const BuildOptions& o = {}) {
  const auto scene = build_bvh<W>(mesh, o);
  const detail::BvhArrays<W>& a = scene->arrays();
  std::size_t finite = 0;
  for (std::size_t i = 0; i < mesh.triangle_count(); ++i) finite += mesh.is_finite_triangle(i) ? 1 : 0;
  if (finite == 0) {
    CHECK(a.nodes.empty());
    CHECK(a.blocks.empty());
    return;
  }
  REQUIRE_FALSE(a.nodes.empty());
  Checker<W> c(mesh, a, o.max_leaf_size);
  c.node(0, 1);
  for (std::size_t i = 0; i < mesh.triangle_count(); ++i)
    CHECK_MESSAGE(c.prim_seen[i] == (mesh.is_finite_triangle(i) ? 1 : 0), "prim ", i);
  for (int seen : c.node_seen) CHECK(seen == 1);    // a tree: every node reached once
  for (int seen : c.block_seen) CHECK(seen == 1);   // every block in exactly one leaf
  // Depth bound of the builder: 64 SAH levels + log2(n) median levels, collapsed.
  CHECK(c.depth <= 64 + 33);

  const SceneStats s = scene->stats();
  CHECK(s.structure == Structure::bvh);
  CHECK(s.width == W);
  CHECK(s.triangles == mesh.triangle_count());
  CHECK(s.referenced_triangles == finite);
  CHECK(s.nodes == a.nodes.size());
  CHECK(s.depth == c.depth);
  std::uint64_t leaves = 0, tris = 0;
  for (std::size_t k = 0; k < s.leaf_size_histogram.size(); ++k) {
    leaves += s.leaf_size_histogram[k];
    tris += k * s.leaf_size_histogram[k];
  }
  CHECK(leaves == s.leaves);
  CHECK(tris == finite);
  CHECK(s.bytes == a.nodes.size() * sizeof(WideNode<W>) + a.blocks.size() * sizeof(TriangleBlock<W>));
  CHECK(s.sah_cost >= 0.0);
  CHECK(s.build_seconds >= 0.0);

  // Binned-SAH builds fill a node's lanes before leaving one empty: a node with an empty lane holds only leaves,
  // each of at most one 8-triangle block (the SAH's unit) — a bigger leaf would have been split into the free lane.
  if (o.quality == BuildQuality::standard) {
    for (const WideNode<W>& n : a.nodes) {
      if (std::none_of(n.child, n.child + W, [](std::uint32_t r) { return ChildRef::is_empty(r); })) continue;
      for (int i = 0; i < W; ++i) {
        const std::uint32_t r = n.child[i];
        if (ChildRef::is_empty(r)) continue;
        REQUIRE(ChildRef::is_leaf(r));
        int tris = 0;
        for (std::uint32_t b = ChildRef::first_block(r); b < ChildRef::first_block(r) + ChildRef::block_count(r); ++b)
          for (int l = 0; l < W; ++l) tris += a.blocks[b].prim[l] != invalid_prim ? 1 : 0;
        CHECK_MESSAGE(tris <= 8, "a leaf of ", tris, " triangles beside an empty lane");
      }
    }
  }
}

template <int W>
bool same_tree(const BvhScene<W>& x, const BvhScene<W>& y) {
  const auto &a = x.arrays(), &b = y.arrays();
  return a.nodes.size() == b.nodes.size() && a.blocks.size() == b.blocks.size() &&
         std::ranges::equal(std::as_bytes(a.nodes), std::as_bytes(b.nodes)) &&  // (memcmp of empty spans is UB)
         std::ranges::equal(std::as_bytes(a.blocks), std::as_bytes(b.blocks));
}

}  // namespace

TEST_CASE_TEMPLATE("bvh build: structural invariants on the standard scenes", WT, Width<4>, Width<8>) {
  constexpr int W = WT::value;
  for (const auto& [name, mesh] : test::standard_meshes(true)) {
    CAPTURE(name);
    check_tree<W>(mesh);
  }
}

TEST_CASE_TEMPLATE("bvh build: big scenes (splits planned from samples) keep exact, tight bounds", WT,
                   Width<4>, Width<8>) {
  constexpr int W = WT::value;
  check_tree<W>(test::random_soup(31, 120000, 1.0f, {}, 0.02f));
  check_tree<W>(test::sphere(150, 150, 1.0f, {}, 0.0f, 4));
  BuildOptions few_bins;
  few_bins.bins = 2;
  check_tree<W>(test::random_soup(32, 40000, 1.0f, {1e5f, 0, 0}, 0.5f), few_bins);
}

TEST_CASE_TEMPLATE("bvh build: options (bins, leaf sizes, costs)", WT, Width<4>, Width<8>) {
  constexpr int W = WT::value;
  const Mesh soup = test::random_soup(11, 3000);
  for (int bins : {2, 3, 16, 32})
    for (int leaf : {1, 2, W, 13, 64}) {
      CAPTURE(bins);
      CAPTURE(leaf);
      BuildOptions o;
      o.bins = bins;
      o.max_leaf_size = leaf;
      check_tree<W>(soup, o);
    }
  BuildOptions cheap;
  cheap.traversal_cost = 0.1f;  // splits beat one-block leaves now
  cheap.intersection_cost = 2.0f;
  check_tree<W>(soup, cheap);
  check_tree<W>(test::duplicates(5000), cheap);
  BuildOptions big;
  big.max_leaf_size = 64;
  big.traversal_cost = 100.0f;  // leaves as large as allowed: 64 / W blocks (16 for W = 4)
  check_tree<W>(soup, big);
  const auto scene = build_bvh<W>(soup, big);
  CHECK(scene->stats().leaf_size_histogram.size() == 65);
}

TEST_CASE_TEMPLATE("bvh build: fast (Morton-order) builds keep every invariant", WT, Width<4>, Width<8>) {
  constexpr int W = WT::value;
  BuildOptions fast;
  fast.quality = BuildQuality::fast;
  for (const auto& [name, mesh] : test::standard_meshes(true)) {
    CAPTURE(name);
    check_tree<W>(mesh, fast);
  }
  for (int leaf : {1, W, 13, 64}) {
    CAPTURE(leaf);
    fast.max_leaf_size = leaf;
    check_tree<W>(test::random_soup(12, 3000), fast);
    check_tree<W>(test::duplicates(3000), fast);  // one Morton code: middle splits only
  }
  // Deterministic across thread counts (the sort and the parallel subtree tasks).
  BuildOptions one, two;
  one.quality = two.quality = BuildQuality::fast;
  one.threads = 1;
  two.threads = 2;
  for (const Mesh& mesh : {test::random_soup(13, 60000, 1.0f, {}, 0.02f), test::sphere(120, 120, 1.0f, {}, 0.02f, 4)}) {
    const auto a = build_bvh<W>(mesh, one), b = build_bvh<W>(mesh, two), c = build_bvh<W>(mesh, two);
    CHECK(same_tree(*a, *b));
    CHECK(same_tree(*b, *c));
    CHECK_FALSE(same_tree(*a, *build_bvh<W>(mesh, BuildOptions{})));  // a different build indeed
  }
}

TEST_CASE("bvh build: quality names and validation") {
  CHECK(std::string(to_string(BuildQuality::fast)) == "fast");
  CHECK(parse_build_quality("standard") == BuildQuality::standard);
  CHECK(parse_build_quality("fast") == BuildQuality::fast);
  CHECK_THROWS_AS(parse_build_quality("quick"), Error);
  BuildOptions bad;
  bad.quality = static_cast<BuildQuality>(7);
  CHECK_THROWS_AS(bad.validate(), Error);
}

TEST_CASE_TEMPLATE("bvh build: tiny scenes", WT, Width<4>, Width<8>) {
  constexpr int W = WT::value;
  // Empty: no nodes, queries miss.
  const auto empty = build_bvh<W>(Mesh{});
  CHECK(empty->arrays().nodes.empty());
  CHECK(empty->stats().nodes == 0);
  // One triangle: a root node whose lane 0 is a one-block leaf, the other lanes empty.
  const auto one = build_bvh<W>(Mesh::from_soup(std::vector<Vec3>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}));
  REQUIRE(one->arrays().nodes.size() == 1);
  const WideNode<W>& root = one->arrays().nodes[0];
  CHECK(ChildRef::is_leaf(root.child[0]));
  CHECK(ChildRef::block_count(root.child[0]) == 1);
  for (int i = 1; i < W; ++i) CHECK(ChildRef::is_empty(root.child[i]));
  CHECK(one->arrays().blocks[0].prim[0] == 0);
  // Fewer triangles than W, and only non-finite triangles.
  for (std::size_t n = 1; n <= W + 1; ++n) check_tree<W>(test::random_soup(n, n));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const Mesh all_bad = Mesh::from_soup(std::vector<Vec3>{{nan, 0, 0}, {1, 0, 0}, {0, 1, 0}, {inf, 0, 0}, {1, 0, 0},
                                                         {0, 1, 0}});
  CHECK(build_bvh<W>(all_bad)->arrays().nodes.empty());
}

TEST_CASE_TEMPLATE("bvh build: degenerate and extreme scenes", WT, Width<4>, Width<8>) {
  constexpr int W = WT::value;
  // Identical centroids: bounded depth via the median fallback.
  const auto dup = build_bvh<W>(test::duplicates(100000));
  CHECK(dup->stats().depth <= 20);
  CHECK(dup->stats().referenced_triangles == 100000);
  // Huge finite coordinates (up to FLT_MAX) are built, not dropped; extents overflow float but not the builder.
  std::vector<Vec3> corners;
  test::Rng rng(5);
  for (int i = 0; i < 300; ++i)
    for (int k = 0; k < 3; ++k) corners.push_back(rng.point_in({{-3e38f, -3e38f, -3e38f}, {3e38f, 3e38f, 3e38f}}));
  corners.push_back({3.4e38f, 3.4e38f, 3.4e38f});
  corners.push_back({-3.4e38f, -3.4e38f, -3.4e38f});
  corners.push_back({0, 0, 0});
  check_tree<W>(Mesh::from_soup(corners));
  // Point-like triangles (zero-area boxes) and a tiny extent next to a huge offset.
  check_tree<W>(test::subdivide(test::grid(2, 2, 1e-30f, {1e5f, 1e5f, 1e5f}), 3));
  check_tree<W>(test::slivers(9, 5000));
  // A deep chain: geometrically shrinking triangles, which SAH splits one at a time.
  std::vector<Vec3> chain;
  for (int i = 0; i < 2000; ++i) {
    const float s = std::ldexp(1.0f, -(i % 120));
    chain.insert(chain.end(), {{s, 0, 0}, {2 * s, 0, 0}, {s, s, 0}});
  }
  check_tree<W>(Mesh::from_soup(chain));
}

TEST_CASE_TEMPLATE("bvh build: deterministic across thread counts and runs", WT, Width<4>, Width<8>) {
  constexpr int W = WT::value;
  // Large enough for parallel binning (>= 65536 references) and parallel subtree tasks.
  // Two clusters of very different extent: the root's two children are both big enough to be split side by side,
  // but the collapse then keeps opening the large cluster's descendants, so the small cluster is split ahead and
  // left unopened -- and split again by its own subtree build (wide_builder.cpp, split_frontier).
  std::vector<Vec3> clusters;
  for (const Mesh& part : {test::random_soup(78, 6000, 100.0f, {}, 5.0f), test::random_soup(79, 3000, 0.01f, {500, 0, 0}, 0.001f)})
    for (std::size_t t = 0; t < part.triangle_count(); ++t) {
      const Triangle tri = part.triangle(t);
      clusters.insert(clusters.end(), {tri.v0, tri.v1, tri.v2});
    }
  const Mesh meshes[] = {test::random_soup(77, 150000, 1.0f, {}, 0.02f), test::sphere(200, 200, 1.0f, {}, 0.02f, 4),
                         test::duplicates(70000), Mesh::from_soup(clusters)};
  for (const Mesh& mesh : meshes) {
    BuildOptions one, two, all;
    one.threads = 1;
    two.threads = 2;
    const auto a = build_bvh<W>(mesh, one);
    const auto b = build_bvh<W>(mesh, two);
    const auto c = build_bvh<W>(mesh, all);
    const auto d = build_bvh<W>(mesh, two);
    CHECK(same_tree(*a, *b));
    CHECK(same_tree(*a, *c));
    CHECK(same_tree(*b, *d));
  }
}

TEST_CASE_TEMPLATE("bvh build: deterministic with non-default options and more threads than cores", WT,
                   Width<4>, Width<8>) {
  constexpr int W = WT::value;
  // Small-range bucket counts (bins below and above small_range_bins), small and large leaves, and 3 or 5 threads
  // (oversubscribed on a small host: tasks are stolen in other orders).
  const Mesh mesh = test::random_soup(81, 90000, 1.0f, {}, 0.02f);
  for (int bins : {4, 32})
    for (int leaf : {2, 16}) {
      CAPTURE(bins);
      CAPTURE(leaf);
      BuildOptions one, three, five;
      one.bins = three.bins = five.bins = bins;
      one.max_leaf_size = three.max_leaf_size = five.max_leaf_size = leaf;
      one.threads = 1;
      three.threads = 3;
      five.threads = 5;
      const auto a = build_bvh<W>(mesh, one);
      CHECK(same_tree(*a, *build_bvh<W>(mesh, three)));
      CHECK(same_tree(*a, *build_bvh<W>(mesh, five)));
    }
}

TEST_CASE("bvh build: Scene facade builds both widths and reports stats") {
  const Mesh mesh = test::sphere(32, 64);
  for (int w : {4, 8}) {
    BuildOptions o;
    o.width = w;
    const Scene scene = Scene::build(mesh, o);
    CHECK(scene.structure() == Structure::bvh);
    CHECK(scene.width() == w);
    const SceneStats s = scene.stats();
    CHECK(s.referenced_triangles == mesh.triangle_count());
    CHECK(s.nodes > 0);
    CHECK(s.sah_cost > 0.0);
    CHECK(s.bytes_per_triangle > 0.0);
    CHECK(s.bytes_per_triangle < 80.0);
  }
}
