#pragma once
// The KD-tree's proximity traversal (scalar): nearest-first over node boxes split from the root box, culling every
// box farther than the current radius (best-first search with a shrinking radius).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "kdtree/kdtree_scene.hpp"

namespace mq::detail {

/// Squared distance from p to the box, in double (no overflow for coordinates up to float's range).
inline double kd_box_distance2(Vec3 p, const Aabb& b) {
  double d2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double lo = b.lo[k], hi = b.hi[k], x = p[k];
    const double d = x < lo ? lo - x : (x > hi ? x - hi : 0.0);
    d2 += d * d;
  }
  return d2;
}

/// A bound on the rounding in the per-triangle distances, for queries at p in a tree with root box `bounds`: the
/// double computation (64 double ulps of the largest coordinate magnitude) plus the final rounding of a distance to
/// float (4 float ulps of the radius, added by the caller).
inline double kd_distance_slack(Vec3 p, const Aabb& bounds) {
  double m = 0.0;
  for (int k = 0; k < 3; ++k)
    m = std::max({m, std::fabs(double(p[k])), std::fabs(double(bounds.lo[k])), std::fabs(double(bounds.hi[k]))});
  return 64.0 * std::numeric_limits<double>::epsilon() * m + std::numeric_limits<double>::min();
}

/// Visits the leaves whose boxes lie within `radius` (+ slack) of p, nearest pending box first. leaf(first, count, radius)
/// tests the triangles prim_indices[first, first + count) and may shrink `radius`; boxes beyond the current radius
/// are culled. radius = +inf visits every leaf.
template <class Leaf>
void kd_visit_near(const KdTreeArrays& a, Vec3 p, float radius, Leaf&& leaf) {
  if (a.nodes.empty()) return;
  const double slack = kd_distance_slack(p, a.bounds);
  const auto beyond = [&](double d2) {
    const double r = double(radius) * (1.0 + 4.0 * std::numeric_limits<float>::epsilon()) + slack;
    return d2 > r * r;
  };
  // Best-first (Hjaltason, Samet 1999): descend into the nearer child directly, keep the farther one in a min-heap
  // on box distance, and continue from the nearest pending box, so the radius shrinks early and the walk stops at
  // the first pending box beyond it. The heap storage is per thread and reused (no allocation once warm).
  struct Entry {
    double d2;
    std::uint32_t node;
    Aabb box;
  };
  thread_local std::vector<Entry> heap;
  heap.clear();
  const auto farther = [](const Entry& x, const Entry& y) { return x.d2 > y.d2; };
  std::uint32_t node = 0;
  Aabb box = a.bounds;
  double d2 = kd_box_distance2(p, box);
  for (;;) {
    if (!beyond(d2)) {
      const KdNode n = a.nodes[node];
      if (!n.is_leaf()) {
        const int axis = n.axis();
        const float s = n.split();
        Aabb below = box, above = box;
        if (axis == 0) below.hi.x = above.lo.x = s;
        if (axis == 1) below.hi.y = above.lo.y = s;
        if (axis == 2) below.hi.z = above.lo.z = s;
        const double db = kd_box_distance2(p, below), da = kd_box_distance2(p, above);
        if (db <= da) {
          if (!beyond(da)) heap.push_back({da, n.above_child(), above}), std::push_heap(heap.begin(), heap.end(), farther);
          node = node + 1, box = below, d2 = db;
        } else {
          if (!beyond(db)) heap.push_back({db, node + 1, below}), std::push_heap(heap.begin(), heap.end(), farther);
          node = n.above_child(), box = above, d2 = da;
        }
        continue;
      }
      if (n.count() > 0) leaf(n.first(), n.count(), radius);
    }
    if (heap.empty()) return;
    std::pop_heap(heap.begin(), heap.end(), farther);
    const Entry e = heap.back();
    heap.pop_back();
    if (beyond(e.d2)) return;  // every other pending box is at least as far
    node = e.node, box = e.box, d2 = e.d2;
  }
}

}  // namespace mq::detail
