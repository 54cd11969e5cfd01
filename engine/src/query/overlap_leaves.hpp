#pragma once
// The leaf-pair work of mesh-mesh traversal: every triangle of leaf A against the triangles of leaf B whose
// bounding boxes overlap its box (one SIMD test per B block), then the exact triangle-triangle test.
#include <cstdint>
#include <span>

#include "bvh/triangle_block.hpp"
#include "bvh/wide_node.hpp"
#include "meshquery/mesh.hpp"
#include "simd/box_overlap.hpp"

namespace mq::detail {

template <int W>
inline Triangle block_triangle(const TriangleBlock<W>& b, int i) {
  return {{b.v0_x[i], b.v0_y[i], b.v0_z[i]}, {b.v1_x[i], b.v1_y[i], b.v1_z[i]}, {b.v2_x[i], b.v2_y[i], b.v2_z[i]}};
}

/// Bit set of the real (non-padding) lanes of a block.
template <int W>
inline std::uint32_t real_lanes(const TriangleBlock<W>& b) {
  const simd::vint<W> prims = simd::load_int<W>(b.prim);
  return ~simd::movemask<W>(simd::as_fmask<W>(prims == simd::vint<W>(-1))) & ((1u << W) - 1u);
}

/// The bounding boxes of the W triangles of a block.
template <int W>
inline void triangle_boxes(const TriangleBlock<W>& b, WideBoxes<W>& out) {
  using simd::load;
  const float* v[3][3] = {{b.v0_x, b.v1_x, b.v2_x}, {b.v0_y, b.v1_y, b.v2_y}, {b.v0_z, b.v1_z, b.v2_z}};
  float* lo[3] = {out.lo_x, out.lo_y, out.lo_z};
  float* hi[3] = {out.hi_x, out.hi_y, out.hi_z};
  for (int axis = 0; axis < 3; ++axis) {
    const auto p0 = load<W>(v[axis][0]), p1 = load<W>(v[axis][1]), p2 = load<W>(v[axis][2]);
    simd::store<W>(lo[axis], simd::min<W>(simd::min<W>(p0, p1), p2));
    simd::store<W>(hi[axis], simd::max<W>(simd::max<W>(p0, p1), p2));
  }
}

inline Aabb triangle_box(const Triangle& t) {
  Aabb box;
  box.grow(t.v0);
  box.grow(t.v1);
  box.grow(t.v2);
  return box;
}

/// Tests leaf `a_ref` of A against leaf `b_ref` of B (B's blocks already in A's frame): for every pair of
/// triangles whose boxes overlap, calls emit(prim_a, prim_b) when test(prim_a, prim_b, tri_a, tri_b) is true;
/// `same_leaf` (self mode, a leaf against itself) skips prim_b <= prim_a. Returns true as soon as emit returns
/// true (early exit).
template <int WA, int WB, class Test, class Emit>
bool intersect_leaves(std::span<const TriangleBlock<WA>> a_blocks, std::uint32_t a_ref,
                      std::span<const TriangleBlock<WB>> b_blocks, std::uint32_t b_ref, bool same_leaf, Test&& test,
                      Emit&& emit) {
  const std::uint32_t a_first = ChildRef::first_block(a_ref), a_count = ChildRef::block_count(a_ref);
  const std::uint32_t b_first = ChildRef::first_block(b_ref), b_count = ChildRef::block_count(b_ref);
  WideBoxes<WB> b_boxes[ChildRef::max_leaf_blocks];
  std::uint32_t b_real[ChildRef::max_leaf_blocks];
  for (std::uint32_t k = 0; k < b_count; ++k) {
    triangle_boxes<WB>(b_blocks[b_first + k], b_boxes[k]);
    b_real[k] = real_lanes<WB>(b_blocks[b_first + k]);
  }
  for (std::uint32_t ka = 0; ka < a_count; ++ka) {
    const TriangleBlock<WA>& ab = a_blocks[a_first + ka];
    for (std::uint32_t la = real_lanes<WA>(ab); la != 0; la = simd::clear_first(la)) {
      const int i = simd::first_bit(la);
      const Triangle ta = block_triangle(ab, i);
      const Aabb box = triangle_box(ta);
      for (std::uint32_t kb = 0; kb < b_count; ++kb) {
        const WideBoxes<WB>& bx = b_boxes[kb];
        std::uint32_t bits = overlap_bits<WB>(bx.lo_x, bx.lo_y, bx.lo_z, bx.hi_x, bx.hi_y, bx.hi_z, box) & b_real[kb];
        const TriangleBlock<WB>& bb = b_blocks[b_first + kb];
        for (; bits != 0; bits = simd::clear_first(bits)) {
          const int j = simd::first_bit(bits);
          if (same_leaf && !(ab.prim[i] < bb.prim[j])) continue;
          if (test(ab.prim[i], bb.prim[j], ta, block_triangle(bb, j)) && emit(ab.prim[i], bb.prim[j])) return true;
        }
      }
    }
  }
  return false;
}

}  // namespace mq::detail
