#pragma once
// The intermediate binary BVH the binned SAH builder produces and collapse.hpp turns into W-wide nodes.
#include <cstdint>
#include "build/build_box.hpp"
#include "build/large_allocator.hpp"
#include "build/prim_refs.hpp"

namespace mq::detail {

/// 32 bytes: the node box and either (leaf) a range of the reference array or (inner) the right child's slot.
/// Slots are assigned without synchronisation so parallel builds are deterministic: a node in slot s over n
/// references owns slots [s, s + 2n - 1); its left child (n_l references) sits at s + 1, its right at s + 2 n_l.
/// Slots inside a leaf's range stay unused (never read).
struct BinaryNode {
  float lo[3];
  std::uint32_t count;  ///< 0: inner node; else the leaf's reference count
  float hi[3];
  std::uint32_t index;  ///< inner: slot of the right child (left is this slot + 1); leaf: first reference

  bool is_leaf() const { return count != 0; }
  /// Half surface area (see BuildBox::half_area).
  double half_area() const {
    double ex = double(hi[0]) - lo[0], ey = double(hi[1]) - lo[1], ez = double(hi[2]) - lo[2];
    return ex * ey + ey * ez + ez * ex;
  }
};
static_assert(sizeof(BinaryNode) == 32);

/// A built binary tree. Empty (no nodes) when there were no usable triangles; otherwise slot 0 is the root.
/// `refs` is the reference array in leaf order (each leaf's references are contiguous).
struct BinaryTree {
  LargeVector<BinaryNode> nodes;  ///< 2 * refs.size() - 1 slots, sparsely used (never zero-filled)
  LargeVector<PrimRef> refs;
};

}  // namespace mq::detail
