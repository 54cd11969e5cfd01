#include "kdtree/kd_events.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

namespace mq::detail {
namespace {

constexpr std::uint64_t index_mask = (std::uint64_t{1} << 30) - 1;

/// Order-preserving bits of a finite float: unsigned comparison of the results orders the floats.
std::uint32_t ordered_bits(float f) {
  const std::uint32_t b = std::bit_cast<std::uint32_t>(f + 0.0f);  // -0 + 0 = +0: one key per position
  return (b & 0x80000000u) ? ~b : (b | 0x80000000u);
}
float from_ordered_bits(std::uint32_t b) {
  return std::bit_cast<float>((b & 0x80000000u) ? (b & 0x7FFFFFFFu) : ~b);
}

KdEvent make_event(float pos, KdEventType type, std::uint32_t index) {
  return std::uint64_t(ordered_bits(pos)) << 32 | std::uint64_t(type) << 30 | index;
}

/// Appends the events of `r` (index i) on `axis` to out.
void push_events(const KdRef& r, int axis, std::uint32_t i, std::vector<KdEvent>& out) {
  const float lo = r.box.lo[axis], hi = r.box.hi[axis];
  if (lo == hi) {
    out.push_back(make_event(lo, kd_planar, i));
  } else {
    out.push_back(make_event(lo, kd_start, i));
    out.push_back(make_event(hi, kd_end, i));
  }
}

/// Comparison by (position, type), ignoring the index.
bool before(KdEvent a, KdEvent b) { return (a >> 30) < (b >> 30); }

}  // namespace

void make_kd_events(std::span<const KdRef> refs, KdEvents& out) {
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<KdEvent>& e = out.axis[axis];
    e.clear();
    e.reserve(2 * refs.size());
    for (std::size_t i = 0; i < refs.size(); ++i) push_events(refs[i], axis, static_cast<std::uint32_t>(i), e);
    std::sort(e.begin(), e.end());
  }
}

KdSplit find_kd_split_sorted(const Aabb& box, std::size_t n, const KdEvents& events, const KdCosts& costs,
                             std::uint64_t budget) {
  const bool use_length = kd_box_measure(box, false) <= 0.0;
  KdSplitEvaluator ev{box, costs, budget, n, use_length, kd_box_measure(box, use_length), {}};
  if (!(ev.node_measure > 0.0) || !std::isfinite(ev.node_measure)) return ev.best;
  for (int axis = 0; axis < 3; ++axis) {
    const float lo = box.lo[axis], hi = box.hi[axis];
    if (!(hi - lo > 0.0f)) continue;
    const std::vector<KdEvent>& e = events.axis[axis];
    // lo_below: references with lo < s (flat ones included); hi_at_or_below: references with hi <= s.
    std::size_t lo_below = 0, hi_at_or_below = 0;
    for (std::size_t i = 0, m = e.size(); i < m;) {
      const std::uint32_t key = std::uint32_t(e[i] >> 32);
      std::size_t count[3] = {0, 0, 0};  // ends, planars, starts at this position
      for (; i < m && std::uint32_t(e[i] >> 32) == key; ++i) ++count[(e[i] >> 30) & 3u];
      const float s = from_ordered_bits(key);
      if (s > lo && s < hi) ev.consider(axis, s, lo_below + count[kd_planar], n - (hi_at_or_below + count[kd_end] + count[kd_planar]));
      lo_below += count[kd_start] + count[kd_planar];
      hi_at_or_below += count[kd_end] + count[kd_planar];
    }
  }
  return ev.best;
}

void split_kd_events(const KdEvents& parent, const KdSides& sides, std::span<const KdRef> below_refs,
                     std::span<const KdRef> above_refs, KdEvents& below, KdEvents& above) {
  std::vector<KdEvent> fresh_below, fresh_above;
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<KdEvent>& b = below.axis[axis];
    std::vector<KdEvent>& a = above.axis[axis];
    b.clear(), a.clear();
    b.reserve(2 * below_refs.size());
    a.reserve(2 * above_refs.size());
    fresh_below.clear(), fresh_above.clear();
    for (const KdEvent ev : parent.axis[axis]) {
      const std::size_t i = ev & index_mask;
      const KdEvent head = ev & ~index_mask;
      switch (sides.side[i]) {
        case 0: b.push_back(head | sides.below_index[i]); break;
        case 1: a.push_back(head | sides.above_index[i]); break;
        default: break;  // on both sides: its bounds were re-clipped, so it gets fresh events (below)
      }
    }
    for (std::size_t i = 0; i < sides.side.size(); ++i) {
      if (sides.side[i] != 2) continue;
      push_events(below_refs[sides.below_index[i]], axis, sides.below_index[i], fresh_below);
      push_events(above_refs[sides.above_index[i]], axis, sides.above_index[i], fresh_above);
    }
    std::sort(fresh_below.begin(), fresh_below.end());
    std::sort(fresh_above.begin(), fresh_above.end());
    const std::size_t nb = b.size(), na = a.size();
    b.insert(b.end(), fresh_below.begin(), fresh_below.end());
    a.insert(a.end(), fresh_above.begin(), fresh_above.end());
    std::inplace_merge(b.begin(), b.begin() + std::ptrdiff_t(nb), b.end(), before);
    std::inplace_merge(a.begin(), a.begin() + std::ptrdiff_t(na), a.end(), before);
  }
}

}  // namespace mq::detail
