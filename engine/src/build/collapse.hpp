#pragma once
// Binary BVH -> W-wide BVH with SoA nodes and SoA triangle blocks.
#include <vector>

#include "build/binary_tree.hpp"
#include "build/large_allocator.hpp"
#include "bvh/triangle_block.hpp"
#include "bvh/wide_node.hpp"
#include "meshquery/mesh.hpp"

namespace mq::detail {

template <int W>
struct WideBvh {
  LargeVector<WideNode<W>> nodes;         ///< nodes[0] is the root; empty for an empty binary tree
  LargeVector<TriangleBlock<W>> blocks;   ///< leaf blocks in leaf order
};

/// Collapses `tree` into W-wide nodes: starting from a binary node's two children, repeatedly opens the inner child
/// with the largest surface area until W children or only leaves remain (Wald, Benthin, Boulos 2008, "Getting Rid
/// of Packets"; Pinto 2010). Children stay in binary-tree order, so leaves (and their blocks) follow the reference
/// order. A binary leaf root becomes lane 0 of a root node. Blocks are filled from `mesh` in parallel (call inside
/// with_threads). Deterministic. Throws mq::Error when a leaf would need more than ChildRef::max_leaf_blocks
/// blocks or the block count exceeds the ChildRef encoding.
template <int W>
WideBvh<W> collapse_to_wide(const BinaryTree& tree, const Mesh& mesh);

}  // namespace mq::detail
