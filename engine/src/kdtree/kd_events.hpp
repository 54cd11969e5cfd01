#pragma once
// The KD-tree's exact split search without a sort per node: each node's reference bounds kept as sorted "events"
// per axis, split into the children's (still sorted) lists when the node is partitioned. Wald, Havran 2006,
// "On building fast kd-trees for ray tracing, and on doing that in O(N log N)", section 4.
#include <cstdint>
#include <span>
#include <vector>

#include "kdtree/kd_sah.hpp"

namespace mq::detail {

/// One bound of one reference on one axis, as a 64-bit key that sorts by (position, type): bits 32..63 the
/// position's order-preserving bits (-0 stored as +0, so equal positions have equal bits), bits 30..31 the type,
/// bits 0..29 the reference's index in its node.
using KdEvent = std::uint64_t;

/// Event types in sweep order at one position: a box ending there, lying flat in it, starting there.
enum KdEventType : std::uint32_t { kd_end = 0, kd_planar = 1, kd_start = 2 };

/// The events of a node's references on each axis, each list sorted by (position, type). A reference with a flat
/// box on an axis has one planar event there, any other a start (lo) and an end (hi) event.
struct KdEvents {
  std::vector<KdEvent> axis[3];
  bool empty() const { return axis[0].empty(); }
};

/// Largest node (in references) whose index fits an event.
inline constexpr std::size_t kd_event_max_refs = (std::size_t{1} << 30) - 1;

/// Sorted events of refs (refs.size() <= kd_event_max_refs).
void make_kd_events(std::span<const KdRef> refs, KdEvents& out);

/// The cheapest split over every candidate plane from sorted events: the same candidates, counts, order of
/// evaluation and therefore result as find_kd_split_exact (each bound strictly inside the box), in O(n).
KdSplit find_kd_split_sorted(const Aabb& box, std::size_t n, const KdEvents& events, const KdCosts& costs,
                             std::uint64_t budget);

/// How the parent's references went to the children: for reference i, side[i] is 0 (below only), 1 (above only) or
/// 2 (both), and index[i] its index in that child (for side 2: below_index[i] / above_index[i]).
struct KdSides {
  std::vector<std::uint8_t> side;
  std::vector<std::uint32_t> below_index, above_index;
};

/// The children's sorted events: the parent's events of one-sided references, re-indexed, merged with fresh
/// events of the references on both sides (their boxes are re-clipped, so their bounds change). below_refs /
/// above_refs: the children's references.
void split_kd_events(const KdEvents& parent, const KdSides& sides, std::span<const KdRef> below_refs,
                     std::span<const KdRef> above_refs, KdEvents& below, KdEvents& above);

}  // namespace mq::detail
