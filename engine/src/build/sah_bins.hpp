#pragma once
// The buckets of the binned SAH: centroid-to-bucket mapping, binning references into per-axis buckets, and the
// sweep that evaluates the planes between them. Wald 2007, "On fast Construction of SAH-based Bounding Volume
// Hierarchies".
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "build/binned_sah.hpp"
#include "build/prim_refs.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {

inline constexpr int max_bins = 32;
/// Ranges of at least this many references are binned and classified in parallel chunks. Low enough that a small
/// scene's top splits (where the whole range is one task) use both threads; a chunk still costs ~10 us of work.
inline constexpr std::size_t parallel_bin_threshold = 1u << 12;

/// Ranges of at least this many references plan their split from a sample of them (every bin_stride(n)-th
/// reference): the best plane of a big range hardly depends on seeing all of them, while binning them all is the
/// build's biggest pass over memory at the top of the tree. The children's boxes then come from the partition,
/// which sees every reference, so node bounds stay exact. (Sampled SAH evaluation: Hunt, Mark, Stoll 2006, "Fast
/// kd-tree construction with an adaptive error-bounded heuristic".)
inline constexpr std::size_t sampled_bin_threshold = std::size_t{1} << 14;

/// The sampling stride for a range of n references: 1 below sampled_bin_threshold, else n / 2^13 rounded down, so
/// a sampled range bins 8K..16K references. Depends on n only (deterministic). Chosen on the bench scenes: the
/// trees' SAH cost moved by -0.2% (armadillo_s2) to +0.07% (overlap), armadillo and sphere20k kept the same trees;
/// sampling 4K..8K from 8K up cost the overlap scene +0.8%.
inline std::size_t bin_stride(std::size_t n) {
  return n < sampled_bin_threshold ? 1 : n >> 13;
}

/// The chunk length for a parallel pass over n references: at least 2048, and at most ~32 chunks per range so the
/// per-chunk partial results stay small on huge ranges. A multiple of 64 (the partition's bit words). It depends
/// on n only, and the merged results (bucket boxes and counts, centroid boxes: min/max and integer sums) do not
/// depend on the chunking at all, so trees are the same bits for any thread count and any chunk length.
inline std::size_t bin_chunk(std::size_t n) {
  const std::size_t c = std::max<std::size_t>(std::size_t{1} << 11, (n + 31) / 32);
  return (c + 63) / 64 * 64;
}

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

/// Per axis and bucket: the box grown from its references' boxes, and their count. A box is stored as 8 floats
/// (lo, -hi), with hi negated, so growing it is a single 8-lane min and the sweeps need no conversion; lanes 3 and 7
/// carry min-merged id bits and are never read as coordinates. Empty buckets: all lanes +inf.
struct alignas(64) Bins {
  float box[3][max_bins][8];  // not initialised by the constructor: reset() prepares the buckets in use
  std::uint32_t count[3][max_bins];

  Bins() {}

  void reset(int n) {
    const simd::vfloat<8> empty(inf);
    for (int a = 0; a < 3; ++a)
      for (int k = 0; k < n; ++k) {
        simd::store<8>(box[a][k], empty);
        count[a][k] = 0;
      }
  }
  /// Merges another set of buckets (min is exact and counts are integers: the order of merging does not matter).
  void add(const Bins& o, int n) {
    for (int a = 0; a < 3; ++a)
      for (int k = 0; k < n; ++k) {
        simd::store<8>(box[a][k], simd::min<8>(simd::load<8>(box[a][k]), simd::load<8>(o.box[a][k])));
        count[a][k] += o.count[a][k];
      }
  }
};

/// Bins refs[0], refs[stride], ... refs[(count - 1) * stride] into `bins` (reset first): every reference grows
/// its bucket on each axis.
void bin_refs(const PrimRef* refs, std::size_t count, std::size_t stride, const Binner& binner, Bins& bins);

/// Tag for sweep: areas and costs in float, eight planes per vector operation. Exact integers and no overflow
/// only under float_costs_fit (the caller checks); then cost = C_i * (A_l * blocks_l + A_r * blocks_r) rounded in
/// float after every operation.
struct FloatCosts {};

/// True when sweep<FloatCosts> is safe for a range of n references in `box`: block counts below 2^24 (exact in
/// float) and every cost far below FLT_MAX.
inline bool float_costs_fit(const BuildBox& box, std::size_t n, double ci) {
  const double e = std::max({box.extent(0), box.extent(1), box.extent(2)});
  return n < (std::size_t{1} << 24) && ci > 0.0 && 6.0 * e * e * double(n) * ci < 1e36;
}

/// The binned sweep of every splittable axis. For each plane k (between buckets k and k+1) the cost is
/// C_i (A_l blocks_l + A_r blocks_r); a plane counts only when bucket k and the right side are not empty (a plane
/// after an empty bucket has the same sides and cost as the one before it, which wins the tie). The cheapest plane
/// wins; ties: the lowest axis, then the lowest plane. Updates best_cost / best and returns true when some plane
/// was taken; `left_box` / `right_box` receive the (lo, -hi) boxes of the winner's sides.
/// T: the type areas are computed in (float when the extents cannot overflow it, else double; costs in double),
/// or FloatCosts.
template <class T>
bool sweep(const Bins& bins, const bool* splittable, int nb, double ci, int block_shift, double& best_cost,
           Split& best, float* left_box, float* right_box);

/// A (lo, -hi) box back to a BuildBox (flips the sign bits of hi: exact).
inline BuildBox from_neg_box(const float* b) {
  BuildBox out;
  for (int l = 0; l < 4; ++l) {
    out.lo[l] = b[l];
    out.hi[l] = -b[4 + l];
  }
  return out;
}

}  // namespace mq::detail
