#pragma once
// The nodes and leaves one build task produced, with the subtrees its parallel children built on their own, and
// the single copy (flatten) that lays them all out in their final, thread-count independent order.
#include <algorithm>
#include <cstdint>
#include <memory>
#include <vector>

#include "build/executor.hpp"
#include "build/large_allocator.hpp"
#include "bvh/wide_node.hpp"

namespace mq::detail {

/// A leaf found during the build: its references and where its ChildRef goes once blocks are numbered.
struct LeafRecord {
  std::uint32_t first_ref, count;
  std::uint32_t node, lane;
};

/// Node indices are local (0 = the task's root). A subtree built by another task is linked, not copied: `subs`
/// records where it goes (after the first `at_node` local nodes and `at_leaf` local leaves, exactly where splicing
/// it into this tree at that moment would have put it) and which lane points to its root. flatten() then places
/// every node and leaf once, so the result equals building everything sequentially into one array.
template <int W>
struct LocalTree {
  struct Sub {
    std::unique_ptr<LocalTree> tree;
    std::uint32_t node = 0, lane = 0;        ///< the local node and lane whose child is the subtree's root
    std::size_t at_node = 0, at_leaf = 0;    ///< local counts when the subtree was linked
  };
  LargeVector<WideNode<W>> nodes;
  LargeVector<LeafRecord> leaves;
  std::vector<Sub> subs;
  std::size_t total_nodes = 0, total_leaves = 0;  ///< including the subtrees; set by finish()

  /// Sets the totals (the subtrees must be finished).
  void finish() {
    total_nodes = nodes.size();
    total_leaves = leaves.size();
    for (const Sub& s : subs) total_nodes += s.tree->total_nodes, total_leaves += s.tree->total_leaves;
  }
};

/// Writes `t` (finished) to node_dst[node_base ...] and leaf_dst[leaf_base ...] in final order: local nodes and
/// linked subtrees interleaved as recorded, node references and leaf records rebased. Subtrees in parallel.
template <int W>
void flatten(const LocalTree<W>& t, WideNode<W>* node_dst, std::size_t node_base, LeafRecord* leaf_dst,
             std::size_t leaf_base) {
  const std::size_t ns = t.subs.size();
  std::vector<std::size_t> sub_node(ns), sub_leaf(ns);  // final first node / leaf of each subtree
  std::size_t before_nodes = 0, before_leaves = 0;
  for (std::size_t s = 0; s < ns; ++s) {
    sub_node[s] = node_base + t.subs[s].at_node + before_nodes;
    sub_leaf[s] = leaf_base + t.subs[s].at_leaf + before_leaves;
    before_nodes += t.subs[s].tree->total_nodes;
    before_leaves += t.subs[s].tree->total_leaves;
  }
  // Final index of local node i: node_base + i + the sizes of the subtrees linked at or before i.
  auto final_node = [&](std::size_t i) {
    std::size_t lo = 0, hi = ns;  // first subtree with at_node > i
    while (lo < hi) {
      const std::size_t mid = (lo + hi) / 2;
      if (t.subs[mid].at_node <= i) lo = mid + 1;
      else hi = mid;
    }
    return lo == 0 ? node_base + i : sub_node[lo - 1] + t.subs[lo - 1].tree->total_nodes + (i - t.subs[lo - 1].at_node);
  };
  for (std::size_t i = 0; i < t.nodes.size(); ++i) {
    WideNode<W> n = t.nodes[i];
    for (int l = 0; l < W; ++l)
      if (ChildRef::is_inner(n.child[l])) n.child[l] = static_cast<std::uint32_t>(final_node(n.child[l]));
    node_dst[final_node(i)] = n;
  }
  for (std::size_t q = 0; q < ns; ++q)  // the lanes pointing to linked subtrees (still empty refs)
    node_dst[final_node(t.subs[q].node)].child[t.subs[q].lane] = static_cast<std::uint32_t>(sub_node[q]);
  std::size_t k = 0;
  std::size_t dst = leaf_base;
  for (std::size_t j = 0; j < t.leaves.size(); ++j) {
    while (k < ns && t.subs[k].at_leaf <= j) dst += t.subs[k++].tree->total_leaves;
    LeafRecord leaf = t.leaves[j];
    leaf.node = static_cast<std::uint32_t>(final_node(leaf.node));
    leaf_dst[dst++] = leaf;
  }
  parallel_for(ns, 1, [&](std::size_t b, std::size_t e) {
    for (std::size_t q = b; q < e; ++q) flatten(*t.subs[q].tree, node_dst, sub_node[q], leaf_dst, sub_leaf[q]);
  });
}

}  // namespace mq::detail
