#include "kdtree/kd_sah.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace mq::detail {

namespace {

constexpr int max_bins = 32;

// The candidate planes of one axis: s[1..bins-1] are the inner bin boundaries, s[0] = -inf and s[bins] = +inf.
// They are non-decreasing (each is lo + extent * (j / bins) in float, a monotone expression in j).
struct Planes {
  std::array<float, max_bins + 1> s;
  int bins = 0;

  // Smallest j in 1..bins with x < s[j]: a box with lo = x counts below for the planes j..bins-1.
  int first_above(float x, float guess) const {
    int k = std::clamp(static_cast<int>(guess) + 1, 1, bins);
    while (k > 1 && x < s[k - 1]) --k;
    while (k < bins && !(x < s[k])) ++k;
    return k;
  }
  // Largest j in 0..bins-1 with s[j] < x: a box with hi = x counts above for the planes 1..j.
  int last_below(float x, float guess) const {
    int k = std::clamp(static_cast<int>(guess), 0, bins - 1);
    while (k > 0 && !(s[k] < x)) --k;
    while (k < bins - 1 && s[k + 1] < x) ++k;
    return k;
  }
};

}  // namespace

KdSplit find_kd_split(const Aabb& box, std::span<const KdRef> refs, int bins, const KdCosts& costs,
                      std::uint64_t budget) {
  const bool use_length = kd_box_measure(box, false) <= 0.0;
  KdSplitEvaluator ev{box, costs, budget, refs.size(), use_length, kd_box_measure(box, use_length), {}};
  if (!(ev.node_measure > 0.0) || !std::isfinite(ev.node_measure)) return ev.best;
  bins = std::clamp(bins, 2, max_bins);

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

    // starts[j]: boxes whose lo first lies strictly below plane j; ends[j]: boxes whose hi last lies strictly above
    // plane j; planar[j]: boxes lying exactly in plane j (they go below).
    std::array<std::uint64_t, max_bins + 1> starts{}, ends{}, planar{};
    for (const KdRef& r : refs) {
      const float rlo = r.box.lo[axis], rhi = r.box.hi[axis];
      const int c = planes.first_above(rlo, (rlo - lo) * to_bin);
      ++starts[c];
      ++ends[planes.last_below(rhi, (rhi - lo) * to_bin)];
      if (rlo == rhi && c > 1 && planes.s[c - 1] == rlo) ++planar[c - 1];
    }
    std::array<std::uint64_t, max_bins + 1> above{};
    std::uint64_t acc = 0;
    for (int j = bins - 1; j >= 1; --j) {
      acc += ends[j];
      above[j] = acc;
    }
    std::uint64_t below = 0;
    for (int j = 1; j < bins; ++j) {
      below += starts[j];
      const float s = planes.s[j];
      if (!(s > lo && s < hi)) continue;          // collapsed planes of a tiny extent
      if (s == planes.s[j + 1]) continue;         // equal planes: evaluate the last one (it holds the planar count)
      ev.consider(axis, s, below + planar[j], above[j]);
    }
  }
  return ev.best;
}

KdSplit find_kd_split_exact(const Aabb& box, std::span<const KdRef> refs, const KdCosts& costs,
                            std::uint64_t budget, std::vector<float>& scratch) {
  const bool use_length = kd_box_measure(box, false) <= 0.0;
  KdSplitEvaluator ev{box, costs, budget, refs.size(), use_length, kd_box_measure(box, use_length), {}};
  if (!(ev.node_measure > 0.0) || !std::isfinite(ev.node_measure)) return ev.best;
  const std::size_t n = refs.size();
  scratch.resize(5 * n);  // lo bounds, hi bounds, planar positions, and up to 2n merged candidates
  float* los = scratch.data();
  float* his = los + n;
  float* flat = his + n;
  float* cands = flat + n;
  for (int axis = 0; axis < 3; ++axis) {
    const float lo = box.lo[axis], hi = box.hi[axis];
    if (!(hi - lo > 0.0f)) continue;
    std::size_t nflat = 0;
    for (std::size_t i = 0; i < n; ++i) {
      los[i] = refs[i].box.lo[axis];
      his[i] = refs[i].box.hi[axis];
      if (los[i] == his[i]) flat[nflat++] = los[i];
    }
    std::sort(los, los + n);
    std::sort(his, his + n);
    std::sort(flat, flat + nflat);
    // Candidates: every box bound strictly inside the node, in increasing order (a merge of the two lists).
    std::size_t m = static_cast<std::size_t>(std::merge(los, los + n, his, his + n, cands) - cands);
    m = static_cast<std::size_t>(std::unique(cands, cands + m) - cands);
    std::size_t lo_below = 0, hi_at_or_below = 0, flat_below = 0, flat_at_or_below = 0;
    for (std::size_t c = 0; c < m; ++c) {
      const float s = cands[c];
      while (lo_below < n && los[lo_below] < s) ++lo_below;
      while (hi_at_or_below < n && his[hi_at_or_below] <= s) ++hi_at_or_below;
      while (flat_below < nflat && flat[flat_below] < s) ++flat_below;
      while (flat_at_or_below < nflat && flat[flat_at_or_below] <= s) ++flat_at_or_below;
      if (!(s > lo && s < hi)) continue;
      ev.consider(axis, s, lo_below + (flat_at_or_below - flat_below), n - hi_at_or_below);
    }
  }
  return ev.best;
}

}  // namespace mq::detail
