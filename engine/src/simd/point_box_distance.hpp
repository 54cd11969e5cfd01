#pragma once
// Squared distance from one point to all W child boxes of a wide node at once: the node test of closest-point
// traversal (the idea of fcpw's overlapWideBox, include/fcpw/core/wide_query_operations.h). Per axis the gap is
// max(lo - p, p - hi, 0); the squared distance is the sum of the squared gaps (0 inside the box).
// Empty lanes (lo = +inf, hi = -inf) give +inf; callers mask them by their child reference.
#include "bvh/wide_node.hpp"
#include "meshquery/types.hpp"

namespace mq::detail {

namespace lane {
/// max with the x86 maxps rule (b when either is NaN), so the loop vectorizes.
inline float max_(float a, float b) { return a > b ? a : b; }
}  // namespace lane

template <int W>
inline void point_box_distance2(const WideNode<W>& node, Vec3 p, float (&d2)[W]) {
  using lane::max_;
  for (int i = 0; i < W; ++i) {
    float gx = max_(max_(node.lo_x[i] - p.x, p.x - node.hi_x[i]), 0.0f);
    float gy = max_(max_(node.lo_y[i] - p.y, p.y - node.hi_y[i]), 0.0f);
    float gz = max_(max_(node.lo_z[i] - p.z, p.z - node.hi_z[i]), 0.0f);
    d2[i] = gx * gx + gy * gy + gz * gz;
  }
}

}  // namespace mq::detail
