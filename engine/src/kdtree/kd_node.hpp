#pragma once
// The KD-tree node: 8 bytes, in the compact layout of pbrt-v3's KdAccelNode (Pharr, Jakob, Humphreys,
// "Physically Based Rendering", 3rd ed., section 4.4). Nodes are stored depth-first: an inner node's "below" child
// (coordinates <= split) is the next node in the array, its "above" child is stored explicitly.
#include <cstdint>
#include <cstring>

namespace mq::detail {

/// 8 bytes:
///   bytes 0..3  inner: float split position          leaf: uint32 index of its first entry in prim_indices
///   bytes 4..7  bits 0..1 = axis (0, 1, 2) or 3 for a leaf;
///               bits 2..31 = inner: index of the above child; leaf: number of triangles (both < 2^30)
struct KdNode {
  std::uint32_t word0 = 0;
  std::uint32_t word1 = 3;  // an empty leaf

  static constexpr std::uint32_t leaf_tag = 3;
  static constexpr std::uint32_t max_index = (1u << 30) - 1;  ///< largest above-child index / leaf size

  static KdNode make_inner(int axis, float split, std::uint32_t above_child) {
    KdNode n;
    std::memcpy(&n.word0, &split, sizeof(float));
    n.word1 = (above_child << 2) | static_cast<std::uint32_t>(axis);
    return n;
  }
  static KdNode make_leaf(std::uint32_t first, std::uint32_t count) {
    KdNode n;
    n.word0 = first;
    n.word1 = (count << 2) | leaf_tag;
    return n;
  }

  bool is_leaf() const { return (word1 & 3u) == leaf_tag; }
  /// Inner nodes: the split axis 0..2.
  int axis() const { return static_cast<int>(word1 & 3u); }
  /// Inner nodes: the split plane coordinate along axis().
  float split() const {
    float s;
    std::memcpy(&s, &word0, sizeof(float));
    return s;
  }
  /// Inner nodes: index of the child holding coordinates >= split (the child below is this index + 1).
  std::uint32_t above_child() const { return word1 >> 2; }
  /// Leaves: first index into prim_indices and the number of triangles.
  std::uint32_t first() const { return word0; }
  std::uint32_t count() const { return word1 >> 2; }

  friend bool operator==(const KdNode&, const KdNode&) = default;
};

static_assert(sizeof(KdNode) == 8, "KdNode must stay 8 bytes (tree files map it directly)");

}  // namespace mq::detail
