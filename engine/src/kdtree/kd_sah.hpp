#pragma once
// Binned SAH split search for one KD-tree node over its triangles' clipped bounds.
#include <cstdint>
#include <span>
#include <vector>

#include "kdtree/kd_builder.hpp"

namespace mq::detail {

/// One triangle reference during the build: its bounds clipped to the current node, and its id.
struct KdRef {
  Aabb box;
  std::uint32_t prim = 0;
};

/// Which side of the plane `s` on `axis` a reference goes to: below when part of its (conservative, clipped) box lies
/// strictly below, above when part lies strictly above, both when it crosses. A box touching the plane from one side
/// goes to that side only, and a box lying in the plane goes below. Exact for the closed child regions: every point
/// of the triangle inside the node lies in a child that references it (traversals widen their plane decisions by a
/// rounding slack, so a query reaching a point on the plane visits both children).
inline bool kd_goes_below(const Aabb& b, int axis, float s) {
  return b.lo[axis] < s || (b.lo[axis] == s && b.hi[axis] == s);
}
inline bool kd_goes_above(const Aabb& b, int axis, float s) { return b.hi[axis] > s; }

/// A split plane and what it costs.
struct KdSplit {
  int axis = -1;  ///< -1: no valid split
  float split = 0.0f;
  double cost = 0.0;
  std::uint64_t below = 0, above = 0;  ///< reference counts of the two children
};

/// The SAH "area" of a box: the surface area (up to the factor 2), or the total edge length for a flat box with
/// no area, so that splits of planar and linear geometry are still ranked.
inline double kd_box_measure(const Aabb& box, bool use_length) {
  const double ex = double(box.hi.x) - box.lo.x, ey = double(box.hi.y) - box.lo.y, ez = double(box.hi.z) - box.lo.z;
  return use_length ? ex + ey + ez : ex * ey + ey * ez + ez * ex;
}

/// Evaluates the SAH cost of candidate planes of one node and keeps the cheapest (ties: the first evaluated).
struct KdSplitEvaluator {
  const Aabb& box;
  const KdCosts& costs;
  std::uint64_t budget;
  std::uint64_t n;
  bool use_length;
  double node_measure;
  KdSplit best;

  /// The plane s on axis with `below` / `above` references on its sides (skipped beyond the budget, or when every
  /// reference would go to both sides).
  void consider(int axis, float s, std::uint64_t below, std::uint64_t above) {
    if (below + above > budget) return;
    if (below == n && above == n) return;  // every reference on both sides: pure duplication, no progress
    Aabb b = box, a = box;
    if (axis == 0) b.hi.x = a.lo.x = s;
    if (axis == 1) b.hi.y = a.lo.y = s;
    if (axis == 2) b.hi.z = a.lo.z = s;
    const double pb = kd_box_measure(b, use_length) / node_measure;
    const double pa = kd_box_measure(a, use_length) / node_measure;
    const double bonus = (below == 0 || above == 0) ? 1.0 - costs.empty_bonus : 1.0;
    const double cost = costs.traversal + bonus * costs.intersection * (pb * double(below) + pa * double(above));
    if (best.axis < 0 || cost < best.cost) best = {axis, s, cost, below, above};
  }
};

/// The cheapest split of `box` over `refs` with below + above <= budget, candidate planes at the `bins` - 1 inner
/// bin boundaries of each axis; the counts are exact for the planes evaluated. axis == -1 when the box is a point
/// or no plane fits the budget.
KdSplit find_kd_split(const Aabb& box, std::span<const KdRef> refs, int bins, const KdCosts& costs,
                      std::uint64_t budget);

/// The cheapest split over every candidate plane: each reference's lo and hi bound strictly inside the box, i.e.
/// the event sweep of Wald and Havran 2006 (sorted bounds, exact counts), O(n log n). `scratch` is reused storage.
KdSplit find_kd_split_exact(const Aabb& box, std::span<const KdRef> refs, const KdCosts& costs,
                            std::uint64_t budget, std::vector<float>& scratch);

}  // namespace mq::detail
