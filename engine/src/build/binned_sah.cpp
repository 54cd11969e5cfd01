#include "build/binned_sah.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "build/executor.hpp"
#include "build/morton_order.hpp"
#include "build/sah_bins.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {

void BinnedSah::plan(BuildRange& r) const {
  r.split = Split{};
  const std::size_t n = r.size();
  if (n == 1) return;
  const bool may_leaf = n <= static_cast<std::size_t>(p_.max_leaf_size);
  if (p_.morton_codes) {
    if (!may_leaf) r.split.kind = Split::ordered;
    return;
  }
  // One block, and a node visit costing at least a block: no split can beat the leaf (split cost >= C_t).
  if (may_leaf && blocks(n) == 1.0 && p_.traversal_cost >= p_.intersection_cost) return;
  Split best;
  best.kind = Split::median;
  double best_cost = std::numeric_limits<double>::infinity();
  if (r.depth < max_sah_depth) best_cost = p_.traversal_cost * r.box.half_area() + find_sah_split(r, best);
  // Both costs are scaled by the parent's half area (instead of dividing the children's areas by it).
  const double leaf_cost = p_.intersection_cost * blocks(n) * r.box.half_area();
  if (may_leaf && (best.kind == Split::median || leaf_cost <= best_cost)) return;
  r.split = best;
}

void BinnedSah::plan_split(BuildRange& r) const {
  Split best;
  best.kind = Split::median;
  if (p_.morton_codes)
    best.kind = Split::ordered;
  else if (r.depth < max_sah_depth)
    find_sah_split(r, best);
  r.split = best;
}

void BinnedSah::split(const BuildRange& r, BuildRange& left, BuildRange& right) const {
  left = BuildRange{};
  right = BuildRange{};
  std::size_t mid;
  if (r.split.kind == Split::sah) {
    // A plan from every reference already has the children's exact boxes; a sampled plan's boxes are the
    // sample's, so the partition computes them from every reference.
    const bool exact = r.split.exact_boxes;
    mid = partition(r, left.cbox, right.cbox, exact ? nullptr : &left.box, exact ? nullptr : &right.box);
    if (exact) left.box = r.split.left, right.box = r.split.right;
  } else if (r.split.kind == Split::ordered) {
    mid = morton_split(p_.morton_codes, r.begin, r.end);
    left.box = box_of(r.begin, mid);
    right.box = box_of(mid, r.end);
  } else {
    mid = median_split(r);
    bounds(r.begin, mid, left.box, left.cbox);
    bounds(mid, r.end, right.box, right.cbox);
  }
  left.begin = r.begin;
  left.end = right.begin = mid;
  right.end = r.end;
  left.depth = right.depth = r.depth + 1;
  plan(left);
  plan(right);
}

/// Bins r (a sample of it when it is huge, see bin_stride) and evaluates the bins-1 planes of every splittable
/// axis; returns the lowest children's cost C_i (A_l blocks_l + A_r blocks_r) and sets `best` (kind sah) when some
/// plane has references on both sides. A sample whose references all fall on one side of every plane (rare:
/// the range is still splittable) is redone with every reference.
double BinnedSah::find_sah_split(const BuildRange& r, Split& best) const {
  const Binner binner(r.cbox, p_.bins);
  if (!binner.splittable()) return std::numeric_limits<double>::infinity();
  const std::size_t stride = bin_stride(r.size());
  const double cost = sweep_bins(r, binner, stride, best);
  if (stride == 1 || best.kind == Split::sah) return cost;
  return sweep_bins(r, binner, 1, best);
}

/// find_sah_split over the references r.begin + k * stride.
double BinnedSah::sweep_bins(const BuildRange& r, const Binner& binner, std::size_t stride, Split& best) const {
  double best_cost = std::numeric_limits<double>::infinity();
  Bins bins;
  const std::size_t n = r.size() / stride;  // samples; stride 1: every reference
  const PrimRef* first = refs_ + r.begin;
  const int nb = binner.bins;
  if (n >= parallel_bin_threshold) {
    // Chunks merged in chunk order (min/max and counts: exact), so the same bits for any thread count.
    const std::size_t chunk = bin_chunk(n);
    const std::size_t chunks = (n + chunk - 1) / chunk;
    std::vector<Bins> partial(chunks);
    parallel_for(chunks, 1, [&](std::size_t cb, std::size_t ce) {
      for (std::size_t c = cb; c < ce; ++c)
        bin_refs(first + c * chunk * stride, std::min(n, (c + 1) * chunk) - c * chunk, stride, binner, partial[c]);
    });
    bins = partial[0];
    for (std::size_t c = 1; c < chunks; ++c) bins.add(partial[c], nb);
  } else {
    bin_refs(first, n, stride, binner, bins);
  }
  // Areas in float when the box is small enough (the common case), else in double: either way without overflow.
  // Costs in float too (eight planes at a time) when neither they nor the block counts can lose that way.
  const bool float_areas = std::max({r.box.extent(0), r.box.extent(1), r.box.extent(2)}) <=
                           BuildBox::max_float_area_extent;
  const bool splittable[3] = {binner.scale[0] != 0.0f, binner.scale[1] != 0.0f, binner.scale[2] != 0.0f};
  alignas(32) float left[8], right[8];
  const double ci = p_.intersection_cost;
  const bool found =
      !float_areas ? sweep<double>(bins, splittable, nb, ci, block_shift_, best_cost, best, left, right)
      : float_costs_fit(r.box, r.size(), ci)
          ? sweep<FloatCosts>(bins, splittable, nb, ci, block_shift_, best_cost, best, left, right)
          : sweep<float>(bins, splittable, nb, ci, block_shift_, best_cost, best, left, right);
  if (found) {
    best.exact_boxes = stride == 1;
    best.left = from_neg_box(left);
    best.right = from_neg_box(right);
  }
  return best_cost;
}

/// Splits at the median of the centroids on the widest centroid axis, ties broken by triangle id (so identical
/// centroids split by id). Deterministic: nth_element sees a strict total order.
std::size_t BinnedSah::median_split(const BuildRange& r) const {
  int axis = 0;
  for (int a = 1; a < 3; ++a)
    if (r.cbox.extent(a) > r.cbox.extent(axis)) axis = a;
  const std::size_t mid = r.begin + r.size() / 2;
  std::nth_element(refs_ + r.begin, refs_ + mid, refs_ + r.end, [axis](const PrimRef& x, const PrimRef& y) {
    const float cx = x.centroid(axis), cy = y.centroid(axis);
    return cx < cy || (cx == cy && x.id() < y.id());
  });
  return mid;
}

BuildBox BinnedSah::box_of(std::size_t begin, std::size_t end) const {
  using V = simd::vfloat<4>;
  // Two accumulator pairs: independent min/max chains. Lane 3 (id bits in lo, 0 in hi) is never read.
  V lo0(inf), hi0(-inf), lo1(inf), hi1(-inf);
  std::size_t i = begin;
  for (; i + 2 <= end; i += 2) {
    lo0 = simd::min<4>(lo0, simd::load<4>(refs_[i].box.lo)), hi0 = simd::max<4>(hi0, simd::load<4>(refs_[i].box.hi));
    lo1 = simd::min<4>(lo1, simd::load<4>(refs_[i + 1].box.lo));
    hi1 = simd::max<4>(hi1, simd::load<4>(refs_[i + 1].box.hi));
  }
  if (i < end)
    lo0 = simd::min<4>(lo0, simd::load<4>(refs_[i].box.lo)), hi0 = simd::max<4>(hi0, simd::load<4>(refs_[i].box.hi));
  BuildBox b;
  simd::store<4>(b.lo, simd::min<4>(lo0, lo1));
  simd::store<4>(b.hi, simd::max<4>(hi0, hi1));
  return b;
}

void BinnedSah::bounds(std::size_t begin, std::size_t end, BuildBox& box, BuildBox& cbox) const {
  for (std::size_t i = begin; i < end; ++i) {
    const PrimRef& x = refs_[i];
    box.grow(x.box);
    float c[4] = {x.centroid(0), x.centroid(1), x.centroid(2), 0.0f};
    cbox.grow_point(c);
  }
}

}  // namespace mq::detail
