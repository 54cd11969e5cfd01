#include "build/binned_sah.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include "build/executor.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {
namespace {

constexpr int max_bins = 32;
constexpr std::size_t parallel_bin_threshold = 1u << 16;   // bin bigger ranges in parallel chunks...
constexpr std::size_t bin_chunk = 1u << 14;                // ...of this size (fixed: thread-count independent)

/// Maps a reference's centroid to its bucket on each axis. An axis with scale 0 is flat (never split).
struct Binner {
  float base[3];
  float scale[3];
  float last;  ///< bins - 1
  int bins;

  Binner(const BuildBox& cbox, int n) : last(float(n - 1)), bins(n) {
    for (int a = 0; a < 3; ++a) {
      base[a] = cbox.lo[a];
      // 0.99999 keeps the largest centroid in the last bucket; an extent so tiny that the scale overflows: flat.
      const double ext = cbox.extent(a);
      const float s = ext > 0.0 ? float(double(n) * 0.99999 / ext) : 0.0f;
      scale[a] = std::isfinite(s) ? s : 0.0f;
    }
  }
  bool splittable() const { return scale[0] > 0.0f || scale[1] > 0.0f || scale[2] > 0.0f; }
  int bin(const PrimRef& r, int a) const {
    // centroid >= base, so k is in [0, +inf] (inf if the difference overflows; NaN for inf * a flat axis's 0).
    // The comparison maps both to the last bucket before converting.
    const float k = (r.centroid(a) - base[a]) * scale[a];
    return static_cast<int>(k < last ? k : last);
  }
};

/// Per axis and bucket: the box grown from its references' boxes, and their count. While binning, a box's hi is
/// stored negated (lo, -hi), so growing it is a single 8-lane min; finish() restores hi.
struct Bins {
  union {
    BuildBox box[3][max_bins];  // not constructed by Bins(): reset() prepares the buckets in use (3 KiB saved)
  };
  std::uint32_t count[3][max_bins];

  Bins() {}

  void reset(int n) {
    const simd::vfloat<8> empty(inf);  // lo = +inf, -hi = +inf
    for (int a = 0; a < 3; ++a)
      for (int k = 0; k < n; ++k) {
        simd::store<8>(reinterpret_cast<float*>(&box[a][k]), empty);
        count[a][k] = 0;
      }
  }
  /// Merges another chunk's (still negated) buckets.
  void add(const Bins& o, int n) {
    for (int a = 0; a < 3; ++a)
      for (int k = 0; k < n; ++k) {
        for (int l = 0; l < 4; ++l) {
          box[a][k].lo[l] = std::min(box[a][k].lo[l], o.box[a][k].lo[l]);
          box[a][k].hi[l] = std::min(box[a][k].hi[l], o.box[a][k].hi[l]);
        }
        count[a][k] += o.count[a][k];
      }
  }
  /// Turns the negated hi back into hi (empty buckets become lo = +inf, hi = -inf).
  void finish(int n) {
    const simd::vint<4> sign(std::int32_t(0x80000000u));  // flip the sign bit: exact, keeps -0 / +0 apart
    for (int a = 0; a < 3; ++a)
      for (int k = 0; k < n; ++k) {
        float* hi = box[a][k].hi;
        simd::store<4>(hi, simd::as_float<4>(simd::as_int<4>(simd::load<4>(hi)) ^ sign));
      }
  }
};

/// Grows each reference's bucket on every axis by its box. The bucket index is computed for the three axes at
/// once with the same float operations as Binner::bin (so partition() agrees bit for bit); each bucket grows by one
/// 8-lane min of (lo, -hi) (lane 3 of lo carries the id bits: min only, never arithmetic).
void bin_range(const PrimRef* refs, std::size_t begin, std::size_t end, const Binner& binner, Bins& bins) {
  using V = simd::vfloat<4>;
  using V8 = simd::vfloat<8>;
  bins.reset(binner.bins);
  alignas(16) const float base4[4] = {binner.base[0], binner.base[1], binner.base[2], 0.0f};
  alignas(16) const float scale4[4] = {binner.scale[0], binner.scale[1], binner.scale[2], 0.0f};
  alignas(32) const std::uint32_t sign8[8] = {0, 0, 0, 0, 0x80000000u, 0x80000000u, 0x80000000u, 0x80000000u};
  const V base = simd::load<4>(base4), scale = simd::load<4>(scale4);
  const V last(binner.last), half(0.5f), zero(0.0f);
  const simd::vint<8> sign = simd::load_int<8>(sign8);
  const auto xyz = simd::mask_from_bits<4>(0x7);
  for (std::size_t i = begin; i < end; ++i) {
    const V lo = simd::load<4>(refs[i].box.lo), hi = simd::load<4>(refs[i].box.hi);
    // (lo, -hi) by flipping sign bits: no arithmetic, so the id bits in lane 3 (often denormal floats) are inert.
    const V8 lo_neg_hi = simd::as_float<8>(simd::as_int<8>(simd::load<8>(reinterpret_cast<const float*>(&refs[i].box))) ^ sign);
    const V c = half * simd::select<4>(xyz, lo, zero) + half * hi;
    V k = (c - base) * scale;
    k = simd::select<4>(k < last, k, last);  // also maps NaN (inf * 0 on a flat axis) to the last bucket
    alignas(16) float kf[4];
    simd::store<4>(kf, k);
    for (int a = 0; a < 3; ++a) {
      const int kb = static_cast<int>(kf[a]);
      float* b = reinterpret_cast<float*>(&bins.box[a][kb]);  // lo[4] then hi[4]: 8 contiguous floats
      simd::store<8>(b, simd::min<8>(simd::load<8>(b), lo_neg_hi));
      ++bins.count[a][kb];
    }
  }
}

/// Evaluates the planes of axis `a` (SAH cost C_i (A_l blocks_l + A_r blocks_r), C_i = ci), updating best_cost / best when a plane is cheaper (ties: the earlier plane).
template <class T>
void sweep_axis(const Bins& bins, int a, int nb, double ci, int block_shift, double& best_cost, Split& best) {
  auto blocks = [block_shift](std::uint32_t n) { return double((n + (1u << block_shift) - 1) >> block_shift); };
  auto area_of = [](const BuildBox& b) -> T {
    if constexpr (std::is_same_v<T, float>) return b.half_area_float();
    else return b.half_area();
  };
  // Sweep from the right, recording the area and count of buckets k..nb-1 (empty buckets change neither).
  T right_area[max_bins];
  std::uint32_t right_count[max_bins];
  BuildBox acc;
  std::uint32_t cnt = 0;
  T area = 0;
  for (int k = nb - 1; k > 0; --k) {
    if (bins.count[a][k] != 0) {
      acc.grow(bins.box[a][k]);
      cnt += bins.count[a][k];
      area = area_of(acc);
    }
    right_area[k] = area;
    right_count[k] = cnt;
  }
  // Sweep from the left over the planes between bucket k and k+1. A plane after an empty bucket has the same
  // sides (and cost) as the one before it, which wins the tie: skip it.
  acc = BuildBox{};
  cnt = 0;
  for (int k = 0; k < nb - 1; ++k) {
    if (bins.count[a][k] == 0) continue;
    acc.grow(bins.box[a][k]);
    cnt += bins.count[a][k];
    if (right_count[k + 1] == 0) break;
    const double cost = ci * (double(area_of(acc)) * blocks(cnt) +
                                                double(right_area[k + 1]) * blocks(right_count[k + 1]));
    if (cost < best_cost) {
      best_cost = cost;
      best.kind = Split::sah;
      best.axis = a;
      best.bin = k;
    }
  }
}

}  // namespace

void BinnedSah::plan(BuildRange& r) const {
  r.split = Split{};
  const std::size_t n = r.size();
  if (n == 1) return;
  const bool may_leaf = n <= static_cast<std::size_t>(p_.max_leaf_size);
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

void BinnedSah::split(const BuildRange& r, BuildRange& left, BuildRange& right) const {
  left = BuildRange{};
  right = BuildRange{};
  std::size_t mid;
  if (r.split.kind == Split::sah) {
    mid = partition(r, left.cbox, right.cbox);
    left.box = r.split.left;
    right.box = r.split.right;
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

/// Bins r and evaluates the bins-1 planes of every splittable axis; returns the lowest children's cost
/// C_i (A_l blocks_l + A_r blocks_r) and sets `best` (kind sah) when some plane has references on both sides.
double BinnedSah::find_sah_split(const BuildRange& r, Split& best) const {
  const Binner binner(r.cbox, p_.bins);
  double best_cost = std::numeric_limits<double>::infinity();
  if (!binner.splittable()) return best_cost;
  Bins bins;
  const std::size_t n = r.size();
  const int nb = binner.bins;
  if (n >= parallel_bin_threshold) {
    // Fixed chunks, merged in chunk order: the same bits for any thread count.
    const std::size_t chunks = (n + bin_chunk - 1) / bin_chunk;
    std::vector<Bins> partial(chunks);
    parallel_for(chunks, 1, [&](std::size_t cb, std::size_t ce) {
      for (std::size_t c = cb; c < ce; ++c)
        bin_range(refs_, r.begin + c * bin_chunk, std::min(r.end, r.begin + (c + 1) * bin_chunk), binner,
                  partial[c]);
    });
    bins = partial[0];
    for (std::size_t c = 1; c < chunks; ++c) bins.add(partial[c], nb);
  } else {
    bin_range(refs_, r.begin, r.end, binner, bins);
  }
  bins.finish(nb);
  // Areas in float when the box is small enough (the common case), else in double: either way without overflow.
  const bool float_areas = std::max({r.box.extent(0), r.box.extent(1), r.box.extent(2)}) <=
                           BuildBox::max_float_area_extent;
  for (int a = 0; a < 3; ++a) {
    if (binner.scale[a] == 0.0f) continue;
    if (float_areas)
      sweep_axis<float>(bins, a, nb, p_.intersection_cost, block_shift_, best_cost, best);
    else
      sweep_axis<double>(bins, a, nb, p_.intersection_cost, block_shift_, best_cost, best);
  }
  if (best.kind == Split::sah) {
    for (int k = 0; k < nb; ++k) (k <= best.bin ? best.left : best.right).grow(bins.box[best.axis][k]);
  }
  return best_cost;
}

/// In-place two-sided partition by bucket; also grows the children's centroid boxes. Returns the split point.
/// The centroid is computed as in Binner::bin (same float operations), so every reference lands on the side its
/// bucket was counted on.
std::size_t BinnedSah::partition(const BuildRange& r, BuildBox& lcbox, BuildBox& rcbox) const {
  using V = simd::vfloat<4>;
  const Binner binner(r.cbox, p_.bins);
  const int axis = r.split.axis;
  const float base = binner.base[axis], scale = binner.scale[axis];
  // Bucket int(min(k, last)) <= bin  <=>  k < bin + 1 for k in [0, +inf] (NaN: false, like the last bucket).
  const float limit = float(r.split.bin + 1);
  const V half(0.5f), zero(0.0f);
  const auto xyz = simd::mask_from_bits<4>(0x7);
  V llo(inf), lhi(-inf), rlo(inf), rhi(-inf);
  auto centroid = [&](const PrimRef& x) {
    return half * simd::select<4>(xyz, simd::load<4>(x.box.lo), zero) + half * simd::load<4>(x.box.hi);
  };
  auto goes_left = [&](const V& c) {
    const float k = (simd::lane<4>(c, axis) - base) * scale;
    return k < limit;
  };
  std::size_t i = r.begin, j = r.end;
  for (;;) {
    V ci, cj;
    while (i < j && goes_left(ci = centroid(refs_[i]))) {
      llo = simd::min<4>(llo, ci), lhi = simd::max<4>(lhi, ci);
      ++i;
    }
    while (i < j && !goes_left(cj = centroid(refs_[j - 1]))) {
      rlo = simd::min<4>(rlo, cj), rhi = simd::max<4>(rhi, cj);
      --j;
    }
    if (i >= j) break;
    // refs_[i] goes right and refs_[j - 1] goes left: swap them.
    std::swap(refs_[i], refs_[j - 1]);
    rlo = simd::min<4>(rlo, ci), rhi = simd::max<4>(rhi, ci);
    llo = simd::min<4>(llo, cj), lhi = simd::max<4>(lhi, cj);
    ++i;
    --j;
  }
  simd::store<4>(lcbox.lo, llo), simd::store<4>(lcbox.hi, lhi);
  simd::store<4>(rcbox.lo, rlo), simd::store<4>(rcbox.hi, rhi);
  return i;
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

void BinnedSah::bounds(std::size_t begin, std::size_t end, BuildBox& box, BuildBox& cbox) const {
  for (std::size_t i = begin; i < end; ++i) {
    const PrimRef& x = refs_[i];
    box.grow(x.box);
    float c[4] = {x.centroid(0), x.centroid(1), x.centroid(2), 0.0f};
    cbox.grow_point(c);
  }
}

}  // namespace mq::detail
