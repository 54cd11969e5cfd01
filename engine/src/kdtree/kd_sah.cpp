#include "kdtree/kd_sah.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace mq::detail {

double kd_box_measure(const Aabb& box, bool use_length) {
  const double ex = double(box.hi.x) - box.lo.x, ey = double(box.hi.y) - box.lo.y, ez = double(box.hi.z) - box.lo.z;
  return use_length ? ex + ey + ez : ex * ey + ey * ez + ez * ex;
}

namespace {

constexpr int max_bins = 32;

// The candidate planes of one axis: s[1..bins-1] are the inner bin boundaries, s[0] = -inf and s[bins] = +inf.
// They are non-decreasing (each is lo + extent * (j / bins) in float, a monotone expression in j).
struct Planes {
  std::array<float, max_bins + 1> s;
  int bins = 0;

  // Smallest j in 1..bins with x <= s[j]: x counts below for the planes j..bins-1.
  int first_at_or_above(float x, float guess) const {
    int k = std::clamp(static_cast<int>(guess) + 1, 1, bins);
    while (k > 1 && x <= s[k - 1]) --k;
    while (k < bins && x > s[k]) ++k;
    return k;
  }
  // Largest j in 0..bins-1 with s[j] <= x: x counts above for the planes 1..j.
  int last_at_or_below(float x, float guess) const {
    int k = std::clamp(static_cast<int>(guess), 0, bins - 1);
    while (k > 0 && s[k] > x) --k;
    while (k < bins - 1 && s[k + 1] <= x) ++k;
    return k;
  }
};

}  // namespace

KdSplit find_kd_split(const Aabb& box, std::span<const KdRef> refs, int bins, const KdCosts& costs,
                      std::uint64_t budget) {
  KdSplit best;
  bins = std::clamp(bins, 2, max_bins);
  const bool use_length = kd_box_measure(box, false) <= 0.0;
  const double node_measure = kd_box_measure(box, use_length);
  if (!(node_measure > 0.0) || !std::isfinite(node_measure)) return best;

  for (int axis = 0; axis < 3; ++axis) {
    const float lo = box.lo[axis], hi = box.hi[axis];
    const float extent = hi - lo;
    if (!(extent > 0.0f) || !std::isfinite(extent)) continue;
    Planes planes;
    planes.bins = bins;
    planes.s[0] = -inf;
    planes.s[bins] = inf;
    for (int j = 1; j < bins; ++j) planes.s[j] = lo + extent * (static_cast<float>(j) / static_cast<float>(bins));
    const float to_bin = static_cast<float>(bins) / extent;

    // starts[j]: refs whose lo first counts below at plane j; ends[j]: refs whose hi last counts above at plane j.
    std::array<std::uint64_t, max_bins + 1> starts{}, ends{};
    for (const KdRef& r : refs) {
      const float rlo = r.box.lo[axis], rhi = r.box.hi[axis];
      ++starts[planes.first_at_or_above(rlo, (rlo - lo) * to_bin)];
      ++ends[planes.last_at_or_below(rhi, (rhi - lo) * to_bin)];
    }
    std::array<std::uint64_t, max_bins + 1> above{};
    std::uint64_t acc = 0;
    for (int j = bins - 1; j >= 1; --j) {
      acc += ends[j];
      above[j] = acc;
    }
    std::uint64_t below = starts[0];
    for (int j = 1; j < bins; ++j) {
      below += starts[j];
      const float s = planes.s[j];
      if (!(s > lo && s < hi)) continue;  // collapsed planes of a tiny extent
      if (j > 1 && s == planes.s[j - 1]) continue;
      if (below + above[j] > budget) continue;
      Aabb b = box, a = box;
      if (axis == 0) b.hi.x = a.lo.x = s;
      if (axis == 1) b.hi.y = a.lo.y = s;
      if (axis == 2) b.hi.z = a.lo.z = s;
      const double pb = kd_box_measure(b, use_length) / node_measure;
      const double pa = kd_box_measure(a, use_length) / node_measure;
      const double bonus = (below == 0 || above[j] == 0) ? 1.0 - costs.empty_bonus : 1.0;
      const double cost = costs.traversal + bonus * costs.intersection * (pb * double(below) + pa * double(above[j]));
      if (best.axis < 0 || cost < best.cost) best = {axis, s, cost, below, above[j]};
    }
  }
  return best;
}

}  // namespace mq::detail
