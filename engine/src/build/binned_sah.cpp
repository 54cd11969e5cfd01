#include "build/binned_sah.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "build/executor.hpp"

namespace mq::detail {
namespace {

constexpr int max_bins = 32;
constexpr int max_sah_depth = 64;                          // deeper: object median splits (bounded depth)
constexpr std::size_t parallel_bin_threshold = 1u << 16;   // bin bigger ranges in parallel chunks...
constexpr std::size_t bin_chunk = 1u << 14;                // ...of this size (fixed: thread-count independent)
constexpr std::size_t parallel_task_threshold = 1u << 12;  // recurse into bigger ranges as parallel tasks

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

/// Per axis and bucket: the box grown from its references' boxes, and their count.
struct Bins {
  BuildBox box[3][max_bins];
  std::uint32_t count[3][max_bins];

  void reset(int n) {
    for (int a = 0; a < 3; ++a)
      for (int k = 0; k < n; ++k) {
        box[a][k] = BuildBox{};
        count[a][k] = 0;
      }
  }
  void add(const Bins& o, int n) {
    for (int a = 0; a < 3; ++a)
      for (int k = 0; k < n; ++k) {
        box[a][k].grow(o.box[a][k]);
        count[a][k] += o.count[a][k];
      }
  }
};

void bin_range(const PrimRef* refs, std::size_t begin, std::size_t end, const Binner& binner, Bins& bins) {
  bins.reset(binner.bins);
  for (std::size_t i = begin; i < end; ++i) {
    const PrimRef& r = refs[i];
    for (int a = 0; a < 3; ++a) {
      int k = binner.bin(r, a);
      bins.box[a][k].grow(r.box);
      ++bins.count[a][k];
    }
  }
}

/// What to do with a range: a leaf, a split at an SAH plane (buckets 0..bin of `axis` go left), or an object
/// median split (when all centroids coincide, or below max_sah_depth).
struct Split {
  enum Kind { leaf, sah, median } kind = leaf;
  int axis = 0;
  int bin = 0;
  BuildBox left, right;  ///< sah: the children's boxes, from the buckets
};

class Builder {
 public:
  Builder(PrimRef* refs, BinaryNode* nodes, const SahParams& p) : refs_(refs), nodes_(nodes), p_(p) {}

  /// Builds the subtree over refs [begin, end) into `slot`; box and cbox are the range's box and centroid box.
  void build(std::uint32_t slot, std::size_t begin, std::size_t end, const BuildBox& box, const BuildBox& cbox,
             int depth) const {
    BinaryNode& node = nodes_[slot];
    for (int k = 0; k < 3; ++k) {
      node.lo[k] = box.lo[k];
      node.hi[k] = box.hi[k];
    }
    const Binner binner(cbox, p_.bins);
    const Split split = choose_split(begin, end, box, binner, depth);
    if (split.kind == Split::leaf) {
      node.count = static_cast<std::uint32_t>(end - begin);
      node.index = static_cast<std::uint32_t>(begin);
      return;
    }
    BuildBox lbox, rbox, lcbox, rcbox;
    std::size_t mid;
    if (split.kind == Split::sah) {
      mid = partition(begin, end, binner, split, lcbox, rcbox);
      lbox = split.left;
      rbox = split.right;
    } else {
      mid = median_split(begin, end, cbox);
      bounds(begin, mid, lbox, lcbox);
      bounds(mid, end, rbox, rcbox);
    }
    node.count = 0;
    node.index = slot + 2 * static_cast<std::uint32_t>(mid - begin);
    const std::uint32_t right = node.index;
    auto left_task = [&] { build(slot + 1, begin, mid, lbox, lcbox, depth + 1); };
    auto right_task = [&] { build(right, mid, end, rbox, rcbox, depth + 1); };
    if (end - begin >= parallel_task_threshold) {
      parallel_invoke(left_task, right_task);
    } else {
      left_task();
      right_task();
    }
  }

 private:
  double blocks(std::size_t n) const { return double((n + p_.block_width - 1) / p_.block_width); }

  Split choose_split(std::size_t begin, std::size_t end, const BuildBox& box, const Binner& binner,
                     int depth) const {
    const std::size_t n = end - begin;
    if (n == 1) return {};
    const bool may_leaf = n <= static_cast<std::size_t>(p_.max_leaf_size);
    // One block, and a node visit costing at least a block: no split can beat the leaf (split cost >= C_t).
    if (may_leaf && blocks(n) == 1.0 && p_.traversal_cost >= p_.intersection_cost) return {};
    Split best;
    best.kind = Split::median;
    double best_cost = std::numeric_limits<double>::infinity();
    if (depth < max_sah_depth && binner.splittable())
      best_cost = p_.traversal_cost * box.half_area() + find_sah_split(begin, end, binner, best);
    // Both costs are scaled by the parent's half area (instead of dividing the children's areas by it).
    const double leaf_cost = p_.intersection_cost * blocks(n) * box.half_area();
    if (may_leaf && (best.kind == Split::median || leaf_cost <= best_cost)) return {};
    return best;
  }

  /// Bins [begin, end) and evaluates the bins-1 planes of every splittable axis; returns the lowest children's cost
  /// C_i (A_l blocks_l + A_r blocks_r) and
  /// sets `best` (kind sah) when some plane has references on both sides. Ties: lowest axis, then lowest plane.
  double find_sah_split(std::size_t begin, std::size_t end, const Binner& binner, Split& best) const {
    Bins bins;
    const std::size_t n = end - begin;
    const int nb = binner.bins;
    if (n >= parallel_bin_threshold) {
      // Fixed chunks, merged in chunk order: the same bits for any thread count.
      const std::size_t chunks = (n + bin_chunk - 1) / bin_chunk;
      std::vector<Bins> partial(chunks);
      parallel_for(chunks, 1, [&](std::size_t cb, std::size_t ce) {
        for (std::size_t c = cb; c < ce; ++c)
          bin_range(refs_, begin + c * bin_chunk, std::min(end, begin + (c + 1) * bin_chunk), binner, partial[c]);
      });
      bins = partial[0];
      for (std::size_t c = 1; c < chunks; ++c) bins.add(partial[c], nb);
    } else {
      bin_range(refs_, begin, end, binner, bins);
    }
    double best_cost = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
      if (binner.scale[a] == 0.0f) continue;
      // Sweep from the right, recording the area and count of buckets k..nb-1.
      double right_area[max_bins];
      std::uint32_t right_count[max_bins];
      BuildBox acc;
      std::uint32_t cnt = 0;
      for (int k = nb - 1; k > 0; --k) {
        acc.grow(bins.box[a][k]);
        cnt += bins.count[a][k];
        right_area[k] = acc.half_area();
        right_count[k] = cnt;
      }
      // Sweep from the left over the planes between bucket k and k+1.
      acc = BuildBox{};
      cnt = 0;
      for (int k = 0; k < nb - 1; ++k) {
        acc.grow(bins.box[a][k]);
        cnt += bins.count[a][k];
        if (cnt == 0 || right_count[k + 1] == 0) continue;
        double cost = p_.intersection_cost *
                      (acc.half_area() * blocks(cnt) + right_area[k + 1] * blocks(right_count[k + 1]));
        if (cost < best_cost) {
          best_cost = cost;
          best.kind = Split::sah;
          best.axis = a;
          best.bin = k;
        }
      }
    }
    if (best.kind == Split::sah) {
      for (int k = 0; k < nb; ++k) (k <= best.bin ? best.left : best.right).grow(bins.box[best.axis][k]);
    }
    return best_cost;
  }

  /// In-place two-sided partition by bucket; also grows the children's centroid boxes. Returns the split point.
  std::size_t partition(std::size_t begin, std::size_t end, const Binner& binner, const Split& split,
                        BuildBox& lcbox, BuildBox& rcbox) const {
    auto goes_left = [&](const PrimRef& r) { return binner.bin(r, split.axis) <= split.bin; };
    auto grow_c = [](BuildBox& cb, const PrimRef& r) {
      float c[4] = {r.centroid(0), r.centroid(1), r.centroid(2), 0.0f};
      cb.grow_point(c);
    };
    std::size_t i = begin, j = end;
    for (;;) {
      while (i < j && goes_left(refs_[i])) grow_c(lcbox, refs_[i++]);
      while (i < j && !goes_left(refs_[j - 1])) grow_c(rcbox, refs_[--j]);
      if (i >= j) break;
      std::swap(refs_[i], refs_[j - 1]);
      grow_c(lcbox, refs_[i++]);
      grow_c(rcbox, refs_[--j]);
    }
    return i;
  }

  /// Splits at the median of the centroids on the widest centroid axis, ties broken by triangle id (so identical
  /// centroids split by id). Deterministic: nth_element sees a strict total order.
  std::size_t median_split(std::size_t begin, std::size_t end, const BuildBox& cbox) const {
    int axis = 0;
    for (int a = 1; a < 3; ++a)
      if (cbox.extent(a) > cbox.extent(axis)) axis = a;
    const std::size_t mid = begin + (end - begin) / 2;
    std::nth_element(refs_ + begin, refs_ + mid, refs_ + end, [axis](const PrimRef& x, const PrimRef& y) {
      float cx = x.centroid(axis), cy = y.centroid(axis);
      return cx < cy || (cx == cy && x.id() < y.id());
    });
    return mid;
  }

  void bounds(std::size_t begin, std::size_t end, BuildBox& box, BuildBox& cbox) const {
    for (std::size_t i = begin; i < end; ++i) {
      const PrimRef& r = refs_[i];
      box.grow(r.box);
      float c[4] = {r.centroid(0), r.centroid(1), r.centroid(2), 0.0f};
      cbox.grow_point(c);
    }
  }

  PrimRef* refs_;
  BinaryNode* nodes_;
  const SahParams& p_;
};

}  // namespace

BinaryTree build_binned_sah(PrimRefs input, const SahParams& params) {
  BinaryTree tree;
  tree.refs = std::move(input.refs);
  const std::size_t n = tree.refs.size();
  if (n == 0) return tree;
  tree.nodes.resize(2 * n - 1);  // default-initialised: untouched slots cost no work
  Builder builder(tree.refs.data(), tree.nodes.data(), params);
  builder.build(0, 0, n, input.bounds, input.centroid_bounds, 0);
  return tree;
}

}  // namespace mq::detail
