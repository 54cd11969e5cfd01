// KD-tree: structure invariants (every triangle referenced from every leaf it touches, duplication budget, bounded
// depth, determinism across thread counts) and every query answered exactly like the naive baseline.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "kdtree/kd_builder.hpp"
#include "kdtree/kd_clip.hpp"
#include "kdtree/kdtree_scene.hpp"
#include "support/scenes.hpp"

using namespace mq;

namespace {

BuildOptions kd_options(int threads = 0) {
  BuildOptions o;
  o.structure = Structure::kdtree;
  o.threads = threads;
  return o;
}

const detail::KdTreeScene& kd_of(const Scene& s) {
  const auto* kd = dynamic_cast<const detail::KdTreeScene*>(&s.impl());
  REQUIRE(kd != nullptr);
  return *kd;
}

std::size_t finite_triangles(const Mesh& m) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < m.triangle_count(); ++i) n += m.is_finite_triangle(i) ? 1 : 0;
  return n;
}

struct LeafInfo {
  Aabb box;
  std::uint32_t first, count;
};

// All leaves with their boxes, checking node indices on the way.
std::vector<LeafInfo> leaves_of(const detail::KdTreeArrays& a) {
  std::vector<LeafInfo> out;
  if (a.nodes.empty()) return out;
  std::vector<std::pair<std::uint32_t, Aabb>> stack{{0u, a.bounds}};
  while (!stack.empty()) {
    auto [i, box] = stack.back();
    stack.pop_back();
    REQUIRE(i < a.nodes.size());
    const detail::KdNode& n = a.nodes[i];
    if (n.is_leaf()) {
      REQUIRE(std::uint64_t(n.first()) + n.count() <= a.prim_indices.size());
      out.push_back({box, n.first(), n.count()});
      continue;
    }
    REQUIRE(n.above_child() > i + 1);
    const float s = n.split();
    CHECK(s > box.lo[n.axis()]);
    CHECK(s < box.hi[n.axis()]);
    Aabb below = box, above = box;
    if (n.axis() == 0) below.hi.x = above.lo.x = s;
    if (n.axis() == 1) below.hi.y = above.lo.y = s;
    if (n.axis() == 2) below.hi.z = above.lo.z = s;
    stack.push_back({n.above_child(), above});
    stack.push_back({i + 1, below});
  }
  return out;
}

}  // namespace

TEST_CASE("kdtree: node layout round-trips") {
  const auto inner = detail::KdNode::make_inner(2, -1.5f, 12345);
  CHECK_FALSE(inner.is_leaf());
  CHECK(inner.axis() == 2);
  CHECK(inner.split() == -1.5f);
  CHECK(inner.above_child() == 12345);
  const auto leaf = detail::KdNode::make_leaf(77, detail::KdNode::max_index);
  CHECK(leaf.is_leaf());
  CHECK(leaf.first() == 77);
  CHECK(leaf.count() == detail::KdNode::max_index);
}

TEST_CASE("kdtree: clipping a triangle to a box is exact and conservative") {
  const Triangle t{{0, 0, 0}, {4, 0, 0}, {0, 4, 0}};
  Aabb box;
  box.lo = {1, 1, -1};
  box.hi = {2, 2, 1};
  Aabb c = detail::clip_triangle_to_box(t, box);
  CHECK(c.lo == Vec3{1, 1, 0});
  CHECK(c.hi == Vec3{2, 2, 0});
  box.lo = {3, 3, -1};  // beyond the hypotenuse x + y = 4
  box.hi = {5, 5, 1};
  CHECK(detail::clip_triangle_to_box(t, box).is_empty());
  box.lo = {2, 1, -1};  // only the corner region x + y <= 4 within [2,3]x[1,3]
  box.hi = {3, 3, 1};
  c = detail::clip_triangle_to_box(t, box);
  CHECK(c.lo == Vec3{2, 1, 0});
  CHECK(c.hi.x == 3.0f);
  CHECK(c.hi.y == 2.0f);
}

TEST_CASE("kdtree: every triangle is referenced from every leaf it touches; budget and depth hold") {
  for (const auto& [name, mesh] : test::standard_meshes(false)) {
    CAPTURE(name);
    const Scene scene = Scene::build(mesh, kd_options());
    const auto& a = kd_of(scene).arrays();
    const std::size_t n = finite_triangles(mesh);
    const SceneStats st = scene.stats();
    CHECK(st.referenced_triangles == a.prim_indices.size());
    CHECK(double(st.referenced_triangles) <= detail::kd_duplication_budget * double(n) + 1.0);
    CHECK(st.depth <= detail::kd_max_depth(n) + 1);
    CHECK(st.triangles == mesh.triangle_count());
    if (n == 0) {
      CHECK(a.nodes.empty());
      continue;
    }
    const auto leaves = leaves_of(a);
    CHECK(leaves.size() == st.leaves);
    CHECK(st.nodes + st.leaves == a.nodes.size());
    std::uint64_t hist_leaves = 0;
    for (auto c : st.leaf_size_histogram) hist_leaves += c;
    CHECK(hist_leaves == st.leaves);
    for (std::uint32_t p : a.prim_indices) {
      REQUIRE(p < mesh.triangle_count());
      CHECK(mesh.is_finite_triangle(p));
    }
    if (mesh.triangle_count() > 5000) continue;  // the all-pairs check below is quadratic
    std::size_t missing = 0;
    for (const LeafInfo& leaf : leaves) {
      std::vector<std::uint32_t> ids(a.prim_indices.begin() + leaf.first,
                                     a.prim_indices.begin() + leaf.first + leaf.count);
      std::sort(ids.begin(), ids.end());
      for (std::uint32_t p = 0; p < mesh.triangle_count(); ++p) {
        if (!mesh.is_finite_triangle(p)) continue;
        if (detail::clip_triangle_to_box(mesh.triangle(p), leaf.box).is_empty()) continue;
        if (!std::binary_search(ids.begin(), ids.end(), p)) ++missing;
      }
    }
    CHECK(missing == 0);
  }
}

TEST_CASE("kdtree: bitwise identical for 1 and 2 threads, and fast on degenerate input") {
  for (const auto& [name, mesh] : test::standard_meshes(true)) {
    CAPTURE(name);
    const Scene s1 = Scene::build(mesh, kd_options(1));
    const Scene s2 = Scene::build(mesh, kd_options(2));
    const auto& a1 = kd_of(s1).arrays();
    const auto& a2 = kd_of(s2).arrays();
    REQUIRE(a1.nodes.size() == a2.nodes.size());
    REQUIRE(a1.prim_indices.size() == a2.prim_indices.size());
    CHECK(std::memcmp(a1.nodes.data(), a2.nodes.data(), a1.nodes.size_bytes()) == 0);
    CHECK(std::memcmp(a1.prim_indices.data(), a2.prim_indices.data(), a1.prim_indices.size_bytes()) == 0);
    const std::size_t n = finite_triangles(mesh);
    CHECK(double(a1.prim_indices.size()) <= detail::kd_duplication_budget * double(n) + 1.0);
    const SceneStats st = s1.stats();
    CHECK(st.depth <= detail::kd_max_depth(n) + 1);
    MESSAGE(name << ": " << n << " tris, " << st.nodes << " inner, " << st.leaves << " leaves, depth " << st.depth
                 << ", refs " << st.referenced_triangles << ", sah " << st.sah_cost << ", "
                 << st.bytes_per_triangle << " B/tri, " << st.build_seconds * 1e3 << " ms");
  }
}
