#pragma once
// Binned surface area heuristic: decides how a range of primitive references splits, and partitions it in place.
// Wald 2007, "On fast Construction of SAH-based Bounding Volume Hierarchies"; Pharr, Jakob, Humphreys,
// "Physically Based Rendering" (4th ed.) 7.3 "Bounding Volume Hierarchies".
#include <cstddef>

#include "build/prim_refs.hpp"

namespace mq::detail {

struct Binner;

struct SahParams {
  int bins = 16;            ///< buckets per axis, 2..32
  int max_leaf_size = 8;    ///< 1..64; larger ranges are always split
  int block_width = 8;      ///< leaf cost counts ceil(n / block_width) triangle blocks; a power of two
  double traversal_cost = 1.0;
  double intersection_cost = 1.0;  ///< per triangle block
  /// Fast builds (BuildQuality::fast): the references' Morton codes, the references sorted by them
  /// (sort_by_morton). Then every range that does not fit a leaf splits where its codes' highest differing bit
  /// flips (Split::ordered), nothing is binned or moved, and bins and costs are unused.
  const std::uint32_t* morton_codes = nullptr;
};

/// How a range splits: not at all (a leaf), at an SAH plane (buckets 0..bin of `axis` go left), at the object
/// median (all centroids coincide, or the range lies deeper than max_sah_depth: this bounds the depth), or, in a fast
/// build, at the Morton split of the already sorted range (ordered).
struct Split {
  enum Kind { leaf, sah, median, ordered } kind = leaf;
  int axis = 0;
  int bin = 0;
  /// sah: false when the plane was chosen from a sample of the range (see bin_stride); then `left` and `right`
  /// are the sample's boxes and the partition computes the exact ones.
  bool exact_boxes = true;
  BuildBox left, right;  ///< sah: the children's boxes, merged from the buckets
};

/// A range [begin, end) of the reference array with its box, centroid box, binary-tree depth and planned split.
struct BuildRange {
  std::size_t begin = 0, end = 0;
  BuildBox box, cbox;
  int depth = 0;
  Split split;
  std::size_t size() const { return end - begin; }
};

/// Below this binary depth every split is an object median split, so depth <= max_sah_depth + log2(n).
inline constexpr int max_sah_depth = 64;

class BinnedSah {
 public:
  BinnedSah(PrimRef* refs, const SahParams& params) : refs_(refs), p_(params) {
    while ((1 << block_shift_) < p_.block_width) ++block_shift_;
  }

  /// Plans r.split: bins the centroids per axis in one pass (in fixed parallel chunks when large, merged in chunk
  /// order, so the result does not depend on the thread count), evaluates the bins - 1 planes of each axis and
  /// takes the cheapest (ties: lowest axis, then plane); a leaf when r fits a leaf and no plane beats the leaf
  /// cost C_i * ceil(n / block_width) * area.
  void plan(BuildRange& r) const;

  /// Plans r.split as a split even where a leaf would cost less (for a wide node's free lanes, see the
  /// collapse): the cheapest SAH plane, else the object median. Precondition: r.size() >= 2.
  void plan_split(BuildRange& r) const;

  /// Whether r, planned as a leaf, needs more than one triangle block (the collapse may split such leaves to
  /// fill a node's free lanes).
  bool multi_block(const BuildRange& r) const { return blocks(r.size()) > 1.0; }

  /// Partitions r (planned, not a leaf) in place into `left` and `right`, both planned.
  void split(const BuildRange& r, BuildRange& left, BuildRange& right) const;

 private:
  double blocks(std::size_t n) const { return double((n + p_.block_width - 1) >> block_shift_); }
  double find_sah_split(const BuildRange& r, Split& best) const;
  double sweep_bins(const BuildRange& r, const Binner& binner, std::size_t stride, Split& best) const;
  /// Partitions r at its SAH plane; grows the children's centroid boxes, and their boxes too when `boxes` is
  /// given (lbox, rbox: reset by the caller).
  std::size_t partition(const BuildRange& r, BuildBox& lcbox, BuildBox& rcbox, BuildBox* lbox = nullptr,
                        BuildBox* rbox = nullptr) const;
  std::size_t median_split(const BuildRange& r) const;
  void bounds(std::size_t begin, std::size_t end, BuildBox& box, BuildBox& cbox) const;
  /// The union of the boxes of refs [begin, end) (fast builds need no centroid box).
  BuildBox box_of(std::size_t begin, std::size_t end) const;

  PrimRef* refs_;
  SahParams p_;
  int block_shift_ = 0;
};

}  // namespace mq::detail
