#pragma once
// The W-wide BVH node: child bounds as structure-of-arrays so one SIMD slab test covers all W children.
#include <cstdint>

namespace mq::detail {

/// Child reference encoding (32 bits):
///   empty lane : 0xFFFFFFFF (its bounds are lo = +inf, hi = -inf, so no box test ever accepts it)
///   inner node : bit 31 clear, bits 0..30 = index into the node array
///   leaf       : bit 31 set, bits 27..30 = block_count - 1 (1..16 triangle blocks), bits 0..26 = first block index
struct ChildRef {
  static constexpr std::uint32_t empty = 0xFFFFFFFFu;
  static constexpr std::uint32_t leaf_bit = 0x80000000u;
  static constexpr std::uint32_t max_leaf_blocks = 16;
  static constexpr std::uint32_t max_first_block = (1u << 27) - 1 - max_leaf_blocks;  // keeps `empty` unambiguous

  static constexpr bool is_empty(std::uint32_t r) { return r == empty; }
  static constexpr bool is_leaf(std::uint32_t r) { return (r & leaf_bit) != 0 && r != empty; }
  static constexpr bool is_inner(std::uint32_t r) { return (r & leaf_bit) == 0; }
  static constexpr std::uint32_t node_index(std::uint32_t r) { return r; }
  static constexpr std::uint32_t first_block(std::uint32_t r) { return r & ((1u << 27) - 1); }
  static constexpr std::uint32_t block_count(std::uint32_t r) { return ((r >> 27) & 0xFu) + 1; }
  static constexpr std::uint32_t make_inner(std::uint32_t node) { return node; }
  static constexpr std::uint32_t make_leaf(std::uint32_t first, std::uint32_t count) {
    return leaf_bit | ((count - 1) << 27) | first;
  }
};

/// One W-wide node. W = 4: 128 bytes (96 bounds + 16 refs + 16 reserved); W = 8: 256 bytes (192 + 32 + 32).
/// Bounds are conservative (never smaller than the children's true bounds). Unused lanes: empty ref, inverted box.
template <int W>
struct alignas(64) WideNode {
  float lo_x[W], lo_y[W], lo_z[W];
  float hi_x[W], hi_y[W], hi_z[W];
  std::uint32_t child[W];
  /// Always zero. A named member rather than implicit tail padding, so copying a node copies these bytes too
  /// and trees (and tree files) are bitwise deterministic (implicit padding is not preserved by copies).
  std::uint32_t reserved[W];
};

static_assert(sizeof(WideNode<4>) == 128);
static_assert(sizeof(WideNode<8>) == 256);

}  // namespace mq::detail
