#pragma once
// Top-down construction of the W-wide BVH: binned-SAH binary splits, collapsed into W-wide nodes as they are made.
#include "build/binned_sah.hpp"
#include "build/large_allocator.hpp"
#include "build/prim_refs.hpp"
#include "bvh/triangle_block.hpp"
#include "bvh/wide_node.hpp"
#include "meshquery/mesh.hpp"

namespace mq::detail {

template <int W>
struct WideBvh {
  LargeVector<WideNode<W>> nodes;         ///< nodes[0] is the root; empty when there is no usable triangle
  LargeVector<TriangleBlock<W>> blocks;   ///< leaf triangle blocks in leaf order
};

/// Builds the W-wide BVH over `refs` (consumed; partitioned in place) for `mesh`.
///
/// The binary binned-SAH tree (binned_sah.hpp) is collapsed into W-wide nodes while it is built: a wide node starts
/// from one inner binary node and repeatedly opens the inner child with the largest surface area until it has W
/// children or only leaves remain (Wald, Benthin, Boulos 2008, "Getting Rid of Packets"). The result is the same
/// as building the whole binary tree first and collapsing it, without storing it. A tree that is a single leaf
/// becomes lane 0 of a root node. Leaves are packed into TriangleBlock<W>s (padding lanes: invalid_prim, lane 0's
/// vertices), with at most ChildRef::max_leaf_blocks blocks per leaf.
///
/// Parallel through executor.hpp (call inside with_threads): big children become parallel tasks that build into
/// their own arrays, spliced in lane order afterwards, so the tree is bitwise identical for any thread count.
/// Throws mq::Error when the block count exceeds the ChildRef encoding.
/// `fast`: a Morton-order build (BuildQuality::fast): the references are sorted by the Morton codes of their
/// centroids and every range splits at its codes' highest differing bit (sort_by_morton, morton_split); the same
/// collapse, leaves and blocks.
template <int W>
WideBvh<W> build_wide_bvh(PrimRefs refs, const Mesh& mesh, const SahParams& params, bool fast = false);

}  // namespace mq::detail
