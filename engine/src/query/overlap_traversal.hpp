#pragma once
// Simultaneous traversal of two W-wide BVHs (mesh-mesh overlap). A stack holds pairs of subtrees whose boxes
// overlap, each with both boxes in A's frame. A pair of inner nodes opens the one with the larger box (the usual
// rule, e.g. Gottschalk, Lin, Manocha 1996, OBBTree; here with axis-aligned boxes): one SIMD test of the other
// box against all W children of the opened node. B's child boxes are mapped into A's frame conservatively
// (simd/box_overlap.hpp), so a pair is never culled while its triangles might touch. Leaf pairs go to a callback.
//
// Self mode (A and B are the same tree, identity transform): a pair (N, N) opens into the child pairs (i, j) with
// i <= j only, so each unordered pair of leaves is reached exactly once.
#include <cstdint>
#include <span>

#include "bvh/triangle_block.hpp"
#include "bvh/wide_node.hpp"
#include "query/closest_stack.hpp"
#include "simd/box_overlap.hpp"
#include "simd/point_box_distance.hpp"

namespace mq::detail {

/// Two trees to traverse together. B's node boxes are in B's frame and mapped by `b_to_a` (nullptr: identity).
template <int WA, int WB>
struct TreePair {
  std::span<const WideNode<WA>> a;
  std::span<const WideNode<WB>> b;
  const Transform* b_to_a = nullptr;
};

/// One pair of subtrees (child references) with their boxes, both in A's frame.
struct SubtreePair {
  std::uint32_t a, b;
  Aabb box_a, box_b;
};

/// The box of child i of a node.
template <int W>
inline Aabb child_box(const WideNode<W>& n, int i) {
  return Aabb{{n.lo_x[i], n.lo_y[i], n.lo_z[i]}, {n.hi_x[i], n.hi_y[i], n.hi_z[i]}};
}

/// Expands the subtree pair `top` one level: pushes every overlapping child pair onto `out` via out.push(...).
/// Precondition: at least one of top.a, top.b is an inner node.
template <int WA, int WB, bool Self, class Stack>
void expand_pair(const TreePair<WA, WB>& trees, const SubtreePair& top, Stack& out) {
  const bool a_leaf = ChildRef::is_leaf(top.a), b_leaf = ChildRef::is_leaf(top.b);
  if constexpr (Self) {
    if (top.a == top.b) {
      // The same inner node on both sides: child pairs (i, j), i <= j.
      const WideNode<WA>& n = trees.a[ChildRef::node_index(top.a)];
      const std::uint32_t valid = nonempty_children(n);
      for (std::uint32_t bi = valid; bi != 0; bi = simd::clear_first(bi)) {
        const int i = simd::first_bit(bi);
        const Aabb bi_box = child_box(n, i);
        std::uint32_t bits = overlap_bits<WA>(n.lo_x, n.lo_y, n.lo_z, n.hi_x, n.hi_y, n.hi_z, bi_box) & valid;
        bits &= ~((1u << i) - 1u);  // j >= i
        for (; bits != 0; bits = simd::clear_first(bits)) {
          const int j = simd::first_bit(bits);
          out.push(SubtreePair{n.child[i], n.child[j], bi_box, child_box(n, j)});
        }
      }
      return;
    }
  }
  const bool open_a = !a_leaf && (b_leaf || top.box_a.surface_area() >= top.box_b.surface_area());
  if (open_a) {
    const WideNode<WA>& n = trees.a[ChildRef::node_index(top.a)];
    std::uint32_t bits =
        overlap_bits<WA>(n.lo_x, n.lo_y, n.lo_z, n.hi_x, n.hi_y, n.hi_z, top.box_b) & nonempty_children(n);
    for (; bits != 0; bits = simd::clear_first(bits)) {
      const int i = simd::first_bit(bits);
      out.push(SubtreePair{n.child[i], top.b, child_box(n, i), top.box_b});
    }
  } else {
    const WideNode<WB>& n = trees.b[ChildRef::node_index(top.b)];
    std::uint32_t bits;
    WideBoxes<WB> mapped;
    if (trees.b_to_a != nullptr) {
      transform_boxes<WB>(n.lo_x, n.lo_y, n.lo_z, n.hi_x, n.hi_y, n.hi_z, *trees.b_to_a, mapped);
    } else {
      for (int i = 0; i < WB; ++i) {
        mapped.lo_x[i] = n.lo_x[i], mapped.lo_y[i] = n.lo_y[i], mapped.lo_z[i] = n.lo_z[i];
        mapped.hi_x[i] = n.hi_x[i], mapped.hi_y[i] = n.hi_y[i], mapped.hi_z[i] = n.hi_z[i];
      }
    }
    bits = overlap_bits<WB>(mapped.lo_x, mapped.lo_y, mapped.lo_z, mapped.hi_x, mapped.hi_y, mapped.hi_z,
                            top.box_a) &
           nonempty_children(n);
    for (; bits != 0; bits = simd::clear_first(bits)) {
      const int i = simd::first_bit(bits);
      const Aabb box{{mapped.lo_x[i], mapped.lo_y[i], mapped.lo_z[i]}, {mapped.hi_x[i], mapped.hi_y[i], mapped.hi_z[i]}};
      out.push(SubtreePair{top.a, n.child[i], top.box_a, box});
    }
  }
}

/// Depth-first traversal from `start`: calls leaf_pair(a_ref, b_ref) for every overlapping pair of leaves (in
/// self mode each unordered pair once, (L, L) included). Stops early and returns true when leaf_pair returns true.
template <int WA, int WB, bool Self, class LeafPair>
bool traverse_pairs(const TreePair<WA, WB>& trees, const SubtreePair& start, LeafPair&& leaf_pair) {
  SpillStack<SubtreePair, 256> stack;
  stack.push(start);
  while (!stack.empty()) {
    const SubtreePair top = stack.pop();
    if (ChildRef::is_leaf(top.a) && ChildRef::is_leaf(top.b)) {
      if (leaf_pair(top.a, top.b)) return true;
      continue;
    }
    expand_pair<WA, WB, Self>(trees, top, stack);
  }
  return false;
}

}  // namespace mq::detail
