#pragma once
// The depth-first walk of a loaded BVH's nodes that both validation levels share (bvh_validation.cpp: the full proof
// with each leaf's triangle bounds; bvh_integrity.cpp: structure only), with its small helpers.
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <vector>

#include "bvh/triangle_block.hpp"
#include "bvh/wide_node.hpp"
#include "io/bvh_validation.hpp"
#include "meshquery/types.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail::bvh_walk {

struct Walk {
  const std::string& name;
  [[noreturn]] void fail(const std::string& what) const { throw Error(name + ": invalid BVH: " + what); }
};

// A fixed-size set of indices, one bit each. With `concurrent`, test_and_set is atomic (relaxed), so threads may
// mark disjoint or overlapping indices at once and exactly one of two markers of an index sees it already set.
class BitSet {
 public:
  explicit BitSet(std::size_t n, bool concurrent = false) : words_((n + 63) / 64, 0), concurrent_(concurrent) {}
  /// Sets bit i; returns whether it was already set.
  bool test_and_set(std::size_t i) {
    std::uint64_t& w = words_[i / 64];
    const std::uint64_t m = std::uint64_t{1} << (i % 64);
    if (concurrent_) return (std::atomic_ref<std::uint64_t>(w).fetch_or(m, std::memory_order_relaxed) & m) != 0;
    const bool was = (w & m) != 0;
    w |= m;
    return was;
  }
  bool test(std::size_t i) const {
    const std::uint64_t w = concurrent_ ? std::atomic_ref<const std::uint64_t>(words_[i / 64]).load(std::memory_order_relaxed)
                                        : words_[i / 64];
    return (w >> (i % 64)) & 1u;
  }

 private:
  std::vector<std::uint64_t> words_;
  bool concurrent_;
};

template <int W>
inline Aabb lane_box(const WideNode<W>& n, int j) {
  return {{n.lo_x[j], n.lo_y[j], n.lo_z[j]}, {n.hi_x[j], n.hi_y[j], n.hi_z[j]}};
}

inline bool contains(const Aabb& outer, const Aabb& inner) {
  if (inner.is_empty()) return true;
  return outer.lo.x <= inner.lo.x && outer.lo.y <= inner.lo.y && outer.lo.z <= inner.lo.z &&
         inner.hi.x <= outer.hi.x && inner.hi.y <= outer.hi.y && inner.hi.z <= outer.hi.z;
}

inline std::uint32_t bits_of(float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, sizeof(u));
  return u;
}

// The exact bounds of one block's stored (non-padding) triangles; inverted when the block holds none.
struct BlockBox {
  float lo[3], hi[3];
};

inline std::string at(std::size_t node, int lane) {
  return "node " + std::to_string(node) + " lane " + std::to_string(lane);
}

// The lane boxes of node n: empty lanes with exactly the inverted box (+inf, -inf: no box test accepts them), used
// lanes with lo <= hi (no NaN). One SIMD test of all W lanes; only a failing node is re-read lane by lane, which
// names its first bad lane.
template <int W>
void check_lane_boxes(const WideNode<W>& node, std::size_t n, const Walk& walk) {
  using VF = simd::vfloat<W>;
  const VF lx = simd::load<W>(node.lo_x), ly = simd::load<W>(node.lo_y), lz = simd::load<W>(node.lo_z);
  const VF hx = simd::load<W>(node.hi_x), hy = simd::load<W>(node.hi_y), hz = simd::load<W>(node.hi_z);
  const auto empty = simd::as_fmask<W>(simd::load_int<W>(node.child) == simd::vint<W>(-1));
  const auto inverted = (lx == VF(inf)) && (ly == VF(inf)) && (lz == VF(inf)) && (hx == VF(-inf)) &&
                        (hy == VF(-inf)) && (hz == VF(-inf));
  const auto ordered = (lx <= hx) && (ly <= hy) && (lz <= hz);
  if (simd::movemask<W>((empty && inverted) || (!empty && ordered)) == (1u << W) - 1u) return;
  for (int j = 0; j < W; ++j) {
    const Aabb box = lane_box(node, j);
    if (ChildRef::is_empty(node.child[j])) {
      if (box.lo.x != inf || box.lo.y != inf || box.lo.z != inf || box.hi.x != -inf || box.hi.y != -inf ||
          box.hi.z != -inf)
        walk.fail(at(n, j) + ": empty lane without the inverted (+inf, -inf) box");
    } else if (!(box.lo.x <= box.hi.x && box.lo.y <= box.hi.y && box.lo.z <= box.hi.z)) {
      walk.fail(at(n, j) + ": box with lo > hi or NaN");
    }
  }
}

// One depth-first walk of the tree (lanes in order, so leaves come in (nearly) block order for the builder's
// files): reachability, lane boxes, leaf ranges, each block in exactly one leaf, and every lane box containing the
// exact bounds of the triangles below it. `BoxSource(b)` gives block b's bounds, once per block: for the full proof
// the exact bounds of its stored corners (which the block check proved are the mesh's); for the integrity level an
// empty box, so only the structure is checked.
template <int W, class BoxSource>
class TreeWalk {
 public:
  TreeWalk(std::span<const WideNode<W>> nodes, std::size_t block_count, BoxSource boxes, const Walk& walk)
      : nodes_(nodes), block_count_(block_count), boxes_(boxes), walk_(walk), node_seen_(nodes.size()),
        block_used_(block_count) {}

  void run() {
    walk_tree();
    if (reached_nodes_ != nodes_.size())
      walk_.fail(std::to_string(nodes_.size() - reached_nodes_) + " nodes are unreachable from the root");
    if (used_blocks_ != block_count_)
      for (std::size_t b = 0; b < block_count_; ++b)
        if (!block_used_.test(b)) walk_.fail("block " + std::to_string(b) + " belongs to no leaf");
  }

 private:
  struct Frame {
    std::uint32_t node;
    int lane;
    Aabb exact;  // exact bounds of the triangles below the lanes done so far
  };

  void walk_tree() {
    Frame stack[max_loaded_tree_depth];
    int top = 0;
    stack[0] = {0, 0, Aabb{}};
    node_seen_.test_and_set(0);
    reached_nodes_ = 1;
    check_boxes(0);
    while (top >= 0) {
      Frame& f = stack[top];
      if (f.lane == W) {  // node done: its parent lane's box must contain it
        if (--top >= 0) check_lane(stack[top], stack[top].lane - 1, f.exact);
        continue;
      }
      const int j = f.lane++;
      const WideNode<W>& node = nodes_[f.node];
      const std::uint32_t ref = node.child[j];
      if (ChildRef::is_empty(ref)) continue;  // its box was checked with the node's (check_boxes)
      if (ChildRef::is_leaf(ref)) {
        check_lane(f, j, leaf_bounds(ChildRef::first_block(ref), ChildRef::block_count(ref), f.node, j));
        continue;
      }
      const std::uint32_t c = ChildRef::node_index(ref);
      if (c >= nodes_.size())
        walk_.fail(at(f.node, j) + ": child node " + std::to_string(c) + " >= node count " +
                   std::to_string(nodes_.size()));
      if (node_seen_.test_and_set(c))
        walk_.fail(at(f.node, j) + ": node " + std::to_string(c) + " is referenced twice (cycle or sharing)");
      ++reached_nodes_;
      if (top + 1 >= max_loaded_tree_depth)
        walk_.fail(at(f.node, j) + ": tree deeper than " + std::to_string(max_loaded_tree_depth) + " levels");
      check_boxes(c);
      stack[++top] = {c, 0, Aabb{}};
    }
  }

  // The lane boxes of node n, when the walk first reaches it, which also prefetches its inner children: the walk
  // reaches them soon, and the builder's layout does not put them next to each other in the walk's order (without
  // this the walk waited on a cache miss per node).
  void check_boxes(std::uint32_t n) const {
    const WideNode<W>& node = nodes_[n];
    for (int j = 0; j < W; ++j) {
      const std::uint32_t ref = node.child[j];
      if (!ChildRef::is_inner(ref) || ref >= nodes_.size()) continue;
      const char* child = reinterpret_cast<const char*>(&nodes_[ref]);
      for (std::size_t line = 0; line < sizeof(WideNode<W>); line += 64) __builtin_prefetch(child + line);
    }
    check_lane_boxes<W>(node, n, walk_);
  }


  // Lane j of frame f holds triangles with exact bounds `below`.
  void check_lane(Frame& f, int j, const Aabb& below) {
    if (!contains(lane_box(nodes_[f.node], j), below))
      walk_.fail(at(f.node, j) + ": box does not contain its triangles");
    if (!below.is_empty()) f.exact.grow(below);
  }

  // Exact bounds of one leaf's stored triangles (padding lanes excluded); marks its blocks.
  Aabb leaf_bounds(std::uint32_t first, std::uint32_t count, std::size_t node, int node_lane) {
    if (std::uint64_t{first} + count > block_count_)
      walk_.fail(at(node, node_lane) + ": leaf blocks [" + std::to_string(first) + ", " +
                 std::to_string(std::uint64_t{first} + count) + ") exceed the " + std::to_string(block_count_) +
                 " blocks");
    Aabb box;
    for (std::uint32_t b = first; b < first + count; ++b) {
      if (block_used_.test_and_set(b))
        walk_.fail(at(node, node_lane) + ": block " + std::to_string(b) + " belongs to two leaves");
      ++used_blocks_;
      const BlockBox bb = boxes_(b);
      box.lo = {std::min(box.lo.x, bb.lo[0]), std::min(box.lo.y, bb.lo[1]), std::min(box.lo.z, bb.lo[2])};
      box.hi = {std::max(box.hi.x, bb.hi[0]), std::max(box.hi.y, bb.hi[1]), std::max(box.hi.z, bb.hi[2])};
    }
    return box;
  }

  std::span<const WideNode<W>> nodes_;
  std::size_t block_count_;
  BoxSource boxes_;
  const Walk& walk_;
  BitSet node_seen_, block_used_;
  std::size_t reached_nodes_ = 0, used_blocks_ = 0;
};

}  // namespace mq::detail::bvh_walk
