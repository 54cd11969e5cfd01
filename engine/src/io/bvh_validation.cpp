#include "io/bvh_validation.hpp"

#include <cstring>
#include <vector>

#include "meshquery/types.hpp"

namespace mq::detail {
namespace {

bool same_bits(float a, float b) { return std::memcmp(&a, &b, sizeof(float)) == 0; }

struct Walk {
  const std::string& name;
  [[noreturn]] void fail(const std::string& what) const { throw Error(name + ": invalid BVH: " + what); }
};

template <int W>
Aabb lane_box(const WideNode<W>& n, int j) {
  return {{n.lo_x[j], n.lo_y[j], n.lo_z[j]}, {n.hi_x[j], n.hi_y[j], n.hi_z[j]}};
}

bool contains(const Aabb& outer, const Aabb& inner) {
  if (inner.is_empty()) return true;
  return outer.lo.x <= inner.lo.x && outer.lo.y <= inner.lo.y && outer.lo.z <= inner.lo.z &&
         inner.hi.x <= outer.hi.x && inner.hi.y <= outer.hi.y && inner.hi.z <= outer.hi.z;
}

std::string at(std::size_t node, int lane) {
  return "node " + std::to_string(node) + " lane " + std::to_string(lane);
}

// Exact bounds of the finite triangles of one leaf, checking every block lane on the way.
template <int W>
Aabb check_leaf(const Mesh& mesh, std::span<const TriangleBlock<W>> blocks, std::uint32_t first,
                std::uint32_t count, std::vector<std::uint8_t>& block_used, std::vector<std::uint8_t>& prim_seen,
                const Walk& walk, std::size_t node, int node_lane) {
  const auto where = [&] { return at(node, node_lane); };
  if (std::uint64_t{first} + count > blocks.size())
    walk.fail(where() + ": leaf blocks [" + std::to_string(first) + ", " + std::to_string(std::uint64_t{first} + count) +
              ") exceed the " + std::to_string(blocks.size()) + " blocks");
  Aabb exact;
  for (std::uint32_t b = first; b < first + count; ++b) {
    if (block_used[b]) walk.fail(where() + ": block " + std::to_string(b) + " belongs to two leaves");
    block_used[b] = 1;
    const TriangleBlock<W>& blk = blocks[b];
    for (int k = 0; k < W; ++k) {
      const std::uint32_t p = blk.prim[k];
      if (p == invalid_prim) continue;  // padding lane
      // Messages are built only on failure: this loop runs once per stored triangle.
      const auto lane = [&] { return "block " + std::to_string(b) + " lane " + std::to_string(k); };
      if (p >= mesh.triangle_count())
        walk.fail(lane() + ": prim id " + std::to_string(p) + " >= triangle count " +
                  std::to_string(mesh.triangle_count()));
      if (prim_seen[p]) walk.fail(lane() + ": prim " + std::to_string(p) + " stored twice");
      prim_seen[p] = 1;
      const Triangle t = mesh.triangle(p);
      const Vec3 stored[3] = {{blk.v0_x[k], blk.v0_y[k], blk.v0_z[k]},
                              {blk.v1_x[k], blk.v1_y[k], blk.v1_z[k]},
                              {blk.v2_x[k], blk.v2_y[k], blk.v2_z[k]}};
      const Vec3 source[3] = {t.v0, t.v1, t.v2};
      for (int c = 0; c < 3; ++c)
        if (!same_bits(stored[c].x, source[c].x) || !same_bits(stored[c].y, source[c].y) ||
            !same_bits(stored[c].z, source[c].z))
          walk.fail(lane() + ": corners of prim " + std::to_string(p) + " differ from the mesh");
      if (is_finite(t.v0) && is_finite(t.v1) && is_finite(t.v2)) {
        exact.grow(t.v0);
        exact.grow(t.v1);
        exact.grow(t.v2);
      }
    }
  }
  return exact;
}

}  // namespace

template <int W>
void validate_bvh(const Mesh& mesh, std::span<const WideNode<W>> nodes, std::span<const TriangleBlock<W>> blocks,
                  const std::string& name) {
  const Walk walk{name};
  if (nodes.empty()) {
    if (!blocks.empty()) walk.fail("no nodes but " + std::to_string(blocks.size()) + " blocks");
    for (std::size_t p = 0; p < mesh.triangle_count(); ++p)
      if (mesh.is_finite_triangle(p)) walk.fail("empty tree, but prim " + std::to_string(p) + " is finite");
    return;
  }
  if (nodes.size() > 0x7FFFFFFFull) walk.fail("more nodes than 31-bit child references can address");

  // Pass 1, top-down: reachability, ranges, lanes; records the discovery order (parents before children).
  std::vector<std::uint8_t> visited(nodes.size(), 0), block_used(blocks.size(), 0);
  std::vector<std::uint8_t> prim_seen(mesh.triangle_count(), 0);
  std::vector<std::uint32_t> order{0};
  std::vector<int> depth(nodes.size(), 0);
  std::vector<Aabb> leaf_exact(nodes.size() * W);  // exact bounds behind each leaf lane
  visited[0] = 1;
  depth[0] = 1;
  for (std::size_t i = 0; i < order.size(); ++i) {
    const std::uint32_t n = order[i];
    const WideNode<W>& node = nodes[n];
    for (int j = 0; j < W; ++j) {
      const std::uint32_t ref = node.child[j];
      const Aabb box = lane_box(node, j);
      if (ChildRef::is_empty(ref)) {
        if (box.lo.x != inf || box.lo.y != inf || box.lo.z != inf || box.hi.x != -inf || box.hi.y != -inf ||
            box.hi.z != -inf)
          walk.fail(at(n, j) + ": empty lane without the inverted (+inf, -inf) box");
        continue;
      }
      if (!(box.lo.x <= box.hi.x && box.lo.y <= box.hi.y && box.lo.z <= box.hi.z))
        walk.fail(at(n, j) + ": box with lo > hi or NaN");
      if (ChildRef::is_leaf(ref)) {
        leaf_exact[std::size_t{n} * W + j] = check_leaf<W>(mesh, blocks, ChildRef::first_block(ref),
                                                           ChildRef::block_count(ref), block_used, prim_seen, walk,
                                                           n, j);
        continue;
      }
      const std::uint32_t c = ChildRef::node_index(ref);
      if (c >= nodes.size())
        walk.fail(at(n, j) + ": child node " + std::to_string(c) + " >= node count " + std::to_string(nodes.size()));
      if (visited[c]) walk.fail(at(n, j) + ": node " + std::to_string(c) + " is referenced twice (cycle or sharing)");
      visited[c] = 1;
      depth[c] = depth[n] + 1;
      if (depth[c] > max_loaded_tree_depth)
        walk.fail(at(n, j) + ": tree deeper than " + std::to_string(max_loaded_tree_depth) + " levels");
      order.push_back(c);
    }
  }
  if (order.size() != nodes.size())
    walk.fail(std::to_string(nodes.size() - order.size()) + " nodes are unreachable from the root");
  for (std::size_t b = 0; b < blocks.size(); ++b)
    if (!block_used[b]) walk.fail("block " + std::to_string(b) + " belongs to no leaf");
  for (std::size_t p = 0; p < mesh.triangle_count(); ++p)
    if ((prim_seen[p] != 0) != mesh.is_finite_triangle(p))
      walk.fail(prim_seen[p] ? "prim " + std::to_string(p) + " has non-finite corners but is stored"
                             : "prim " + std::to_string(p) + " is missing from the leaves");

  // Pass 2, bottom-up: every lane box contains the exact bounds of the finite triangles below it.
  std::vector<Aabb> exact(nodes.size());
  for (std::size_t i = order.size(); i-- > 0;) {
    const std::uint32_t n = order[i];
    const WideNode<W>& node = nodes[n];
    for (int j = 0; j < W; ++j) {
      const std::uint32_t ref = node.child[j];
      if (ChildRef::is_empty(ref)) continue;
      const Aabb& below = ChildRef::is_leaf(ref) ? leaf_exact[std::size_t{n} * W + j] : exact[ref];
      if (!contains(lane_box(node, j), below)) walk.fail(at(n, j) + ": box does not contain its triangles");
      if (!below.is_empty()) exact[n].grow(below);
    }
  }
}

template void validate_bvh<4>(const Mesh&, std::span<const WideNode<4>>, std::span<const TriangleBlock<4>>,
                              const std::string&);
template void validate_bvh<8>(const Mesh&, std::span<const WideNode<8>>, std::span<const TriangleBlock<8>>,
                              const std::string&);

}  // namespace mq::detail
