#pragma once
// The integrity-level checks of BVH arrays read from a tree file (mq::Validation::integrity): everything a traversal
// relies on to stay in bounds and terminate, not the semantic proof of bvh_validation.hpp.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "bvh/triangle_block.hpp"
#include "bvh/wide_node.hpp"

namespace mq::detail {

/// Throws mq::Error ("<name>: invalid BVH: node 12 lane 3: ...") unless the nodes form a tree that every traversal
/// can walk safely: nodes[0] is the root; every inner child index is in range and each node is reached exactly once
/// (no cycles, no sharing, nothing unreachable), depth <= max_loaded_tree_depth; empty lanes have the inverted box
/// (lo = +inf, hi = -inf: no box test accepts them), used lanes a box with lo <= hi (no NaN); every leaf range lies
/// inside [0, block_count) and every block belongs to exactly one leaf. An empty node array needs block_count 0.
/// Reads the nodes only; the messages are validate_bvh's for the same faults.
template <int W>
void validate_bvh_tree(std::span<const WideNode<W>> nodes, std::size_t block_count, const std::string& name);

/// validate_bvh_tree's checks as one pass over the nodes in array order, so they can run piece by piece just after
/// the piece is hashed, while it is in cache: feed check(begin, end) consecutive ranges covering [0, nodes.size()),
/// then call finish(). It relies on the builder's layout (every child after its parent: pre-order), in which each
/// node's parent and depth are known when the pass reaches it; a tree laid out otherwise (a child before its parent,
/// or a node not yet reached) makes finish() run validate_bvh_tree itself, so the outcome never depends on the
/// layout. Throws like validate_bvh_tree; scratch: one byte per node and one bit per block.
template <int W>
class BvhTreeCheck {
 public:
  BvhTreeCheck(std::span<const WideNode<W>> nodes, std::size_t block_count, const std::string& name);
  void check(std::size_t begin, std::size_t end);
  void finish();

 private:
  std::span<const WideNode<W>> nodes_;
  std::size_t block_count_;
  const std::string& name_;
  std::vector<std::uint8_t> depth_;      // 0: no parent seen yet; the root has depth 1
  std::vector<std::uint64_t> block_used_;  // one bit per block
  std::size_t used_blocks_ = 0;
  bool general_ = false;  // not pre-order: finish() walks the tree instead
};

/// Throws mq::Error ("<name>: invalid BVH: block 5 lane 2: ...", the first bad lane in array order) unless every
/// lane of blocks[begin, end) is padding (prim == invalid_prim: every kernel masks padding by its prim alone, so its
/// corners are never used) or holds a prim id < triangle_count with nine usable stored coordinates (finite,
/// |x| <= max_coordinate, as the builder stores them). Not checked: that the corners are the mesh's, or that a prim
/// appears once. Preconditions: begin <= end <= blocks.size().
template <int W>
void validate_bvh_blocks(std::span<const TriangleBlock<W>> blocks, std::size_t begin, std::size_t end,
                         std::size_t triangle_count, const std::string& name);

}  // namespace mq::detail
