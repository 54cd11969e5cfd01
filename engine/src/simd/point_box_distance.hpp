#pragma once
// Squared distance from one point to all W child boxes of a wide node at once: the node test of closest-point
// traversal (the idea of fcpw's overlapWideBox, include/fcpw/core/wide_query_operations.h). Per axis the gap is
// max(lo - p, p - hi, 0); the squared distance is the sum of the squared gaps (0 inside the box).
#include <cstdint>

#include "bvh/wide_node.hpp"
#include "meshquery/types.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {

/// Lane i: squared distance from p to child box i. Empty lanes (lo = +inf, hi = -inf) give +inf.
template <int W>
inline simd::vfloat<W> point_box_distance2(const WideNode<W>& node, Vec3 p) {
  using V = simd::vfloat<W>;
  const V px(p.x), py(p.y), pz(p.z), zero(0.0f);
  const V gx = simd::max<W>(simd::max<W>(simd::load<W>(node.lo_x) - px, px - simd::load<W>(node.hi_x)), zero);
  const V gy = simd::max<W>(simd::max<W>(simd::load<W>(node.lo_y) - py, py - simd::load<W>(node.hi_y)), zero);
  const V gz = simd::max<W>(simd::max<W>(simd::load<W>(node.lo_z) - pz, pz - simd::load<W>(node.hi_z)), zero);
  return gx * gx + gy * gy + gz * gz;
}

/// Bit i set <=> child i is not an empty lane.
template <int W>
inline std::uint32_t nonempty_children(const WideNode<W>& node) {
  const simd::vint<W> refs = simd::load_int<W>(node.child);
  return ~simd::movemask<W>(simd::as_fmask<W>(refs == simd::vint<W>(-1))) & ((1u << W) - 1u);
}

}  // namespace mq::detail
