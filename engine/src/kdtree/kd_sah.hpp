#pragma once
// Binned SAH split search for one KD-tree node over its triangles' clipped bounds.
#include <cstdint>
#include <span>

#include "kdtree/kd_builder.hpp"

namespace mq::detail {

/// One triangle reference during the build: its bounds clipped to the current node, and its id.
struct KdRef {
  Aabb box;
  std::uint32_t prim = 0;
};

/// A split plane and what it costs. A reference goes below when box.lo[axis] <= split and above when
/// box.hi[axis] >= split (both when it touches or crosses the plane): conservative, so a ray or point query that
/// reaches the triangle through either child finds it.
struct KdSplit {
  int axis = -1;  ///< -1: no valid split
  float split = 0.0f;
  double cost = 0.0;
  std::uint64_t below = 0, above = 0;  ///< reference counts of the two children
};

/// The SAH "area" of a box: the surface area (up to the factor 2), or the total edge length for a flat box with
/// no area, so that splits of planar and linear geometry are still ranked.
double kd_box_measure(const Aabb& box, bool use_length);

/// The cheapest split of `box` over `refs` with below + above <= budget, candidate planes at the `bins` - 1 inner
/// bin boundaries of each axis; the counts are exact for the planes evaluated. axis == -1 when the box is a point
/// or no plane fits the budget.
KdSplit find_kd_split(const Aabb& box, std::span<const KdRef> refs, int bins, const KdCosts& costs,
                      std::uint64_t budget);

}  // namespace mq::detail
