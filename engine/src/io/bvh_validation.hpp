#pragma once
// The full proof (mq::Validation::full) over BVH arrays read from a tree file, before any query can touch them: the
// structure (as bvh_integrity.hpp) plus that the tree answers exactly like a fresh build over the mesh.
#include <atomic>
#include <cstddef>
#include <functional>
#include <span>
#include <string>

#include "bvh/triangle_block.hpp"
#include "bvh/wide_node.hpp"
#include "meshquery/mesh.hpp"

namespace mq::detail {

/// For tests: 2 makes the block check use its plain-loads path (otherwise only taken for meshes too large for 32-bit
/// gather offsets) instead of SIMD gathers; 0 (or 1) is the normal choice. Both give the same outcome and message.
inline std::atomic<int> block_loads_override{0};

/// Deepest tree (in nodes, root = 1) a loaded file may hold; deeper trees are rejected so fixed-size traversal
/// stacks (sized for the builder's bound: binary depth <= 64 + log2(n) < 100) can never overflow.
inline constexpr int max_loaded_tree_depth = 100;

/// Throws mq::Error ("<name>: node 12 lane 3: ...") unless the arrays form a tree that every traversal can walk
/// safely and that answers exactly like a fresh build over `mesh`:
///  - nodes[0] is the root; every inner child index is in range and each node is reached exactly once (no cycles,
///    no sharing, nothing unreachable), depth <= max_loaded_tree_depth;
///  - empty lanes have the inverted box (lo = +inf, hi = -inf), used lanes a box with lo <= hi (no NaN);
///  - every leaf range lies inside the block array and every block belongs to exactly one leaf;
///  - every block lane holds invalid_prim (padding) or a prim id < triangle count, each prim at most once, whose
///    three stored corners are bitwise the mesh's corners; exactly the triangles with three finite corners are
///    stored (the builder's rule), so no triangle is lost;
///  - every lane box contains the exact bounds of the finite triangles below it.
/// An empty node array must come with an empty block array. `parallel` spreads the work over the current arena's
/// threads (build/executor.hpp); the outcome and the message are the same either way. Without `parallel`,
/// `before_blocks(end)` (when set) is called with increasing `end` before the checks first read blocks below
/// `end`, so a caller can hash those bytes just before they are checked, while they are in cache.
template <int W>
void validate_bvh(const Mesh& mesh, std::span<const WideNode<W>> nodes, std::span<const TriangleBlock<W>> blocks,
                  const std::string& name, bool parallel = false,
                  const std::function<void(std::size_t)>& before_blocks = {});

}  // namespace mq::detail
