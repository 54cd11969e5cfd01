// Closest point and all-triangles-within-radius queries on the W-wide BVH.
//
// The SIMD kernels (point to W boxes, point to W triangles) only filter: every triangle that could change the
// answer is decided by the scalar double-precision reference (math/closest_triangle.hpp) with the rule of the
// naive scene (accel/brute_force.hpp: smallest squared distance in double, ties to the smaller prim id, found when
// the float distance <= max_dist), so the BVH returns exactly the naive answer: same prim, and bitwise the same
// point, distance, u and v.
// (Deferring the reference until after the traversal, shrinking the radius with SIMD distances alone, was tried:
// 4% fewer instructions on armadillo, not worth the extra assumption that the SIMD distance never underestimates.
// Most reference calls are ties anyway: the ~6 triangles around a closest vertex all have to be decided.)
// Children are culled on the larger of their box distance and their oriented-box distance (query/closest_frames.hpp,
// computed on the first query of a scene).
// The batch query visits its points in Morton order and starts each query with a first bound from the recent points'
// winning triangles: the distance to their nearest corner (see closest_points below).
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "build/executor.hpp"
#include "bvh/bvh_scene.hpp"
#include "math/closest_triangle.hpp"
#include "meshquery/geometry.hpp"
#include "query/closest_lanes.hpp"
#include "query/closest_traversal.hpp"
#include "simd/point_triangle_distance.hpp"
#include "simd/point_triangle_exact.hpp"

namespace mq::detail {

namespace {

/// Lower bounds (up to the slack) of the squared distances of a block's lanes, and the bit set of its real
/// (non-padding) lanes whose bound is not above bound2 (NaN lanes included: the reference decides them). The bound
/// is the SIMD triangle distance, raised to the triangles' box distance only in blocks with a thin lane (the lanes
/// the fast kernel gives 0; its fine lanes are already at least their box distance, up to rounding). The box test
/// used to come first, as an early-out for blocks it rejected whole: it rejected 1.1 of the 8.7 blocks per query
/// (armadillo batch), and 4.2 more passed it with no candidate, so its branch was poorly predicted; without it the
/// bvh8 batch got 4-13% faster and single-point queries 1-16% (wall time, min of 6 interleaved runs, twice, on a
/// loaded host) for about the same instructions (callgrind, AVX2 build, batch: armadillo +0.7%, sphere20k -1.3%).
/// Always inlined: out of line, each of a query's ~19 calls paid a call and spilled the point (armadillo, callgrind:
/// -2% instructions per query inlined).
template <int W>
[[gnu::always_inline]] inline std::uint32_t candidate_lanes(const TriangleBlock<W>& blk, Vec3 p, float bound2, float (&d2)[W]) {
  using V = simd::vfloat<W>;
  const simd::vint<W> prims = simd::load_int<W>(blk.prim);
  const std::uint32_t real = ~simd::movemask<W>(simd::as_fmask<W>(prims == simd::vint<W>(-1))) & ((1u << W) - 1u);
  std::uint32_t thin;
  V d = closest_lane_distance2<W>(blk, p, thin);
  if ((thin & real) != 0) d = simd::max<W>(d, point_triangle_box_distance2<W>(blk, p));
  simd::store<W>(d2, d);
  return ~simd::movemask<W>(d > V(bound2)) & real;
}

/// The frames' array for traverse_nearest (null: none).
template <int W>
const ChildFrames<W>* frames_data(const ClosestFrames<W>* f) {
  return f != nullptr && !f->frames.empty() ? f->frames.data() : nullptr;
}

template <int W>
Triangle lane_triangle(const TriangleBlock<W>& blk, int i) {
  return {{blk.v0_x[i], blk.v0_y[i], blk.v0_z[i]}, {blk.v1_x[i], blk.v1_y[i], blk.v1_z[i]},
          {blk.v2_x[i], blk.v2_y[i], blk.v2_z[i]}};
}

/// A block lane: where a query's winning triangle lives, so the next query of a batch can start from it.
template <int W>
struct LaneRef {
  const TriangleBlock<W>* block = nullptr;
  int lane = 0;
};

/// The running answer: the best lane so far by the naive scene's rule (smallest reference squared distance, ties
/// to the smaller prim id). Real lanes hold only usable triangles (the reference's precondition): the builder stores
/// no other (build/prim_refs.cpp, is_buildable) and a tree file that does is rejected on load at either validation
/// level (io/bvh_integrity.cpp, io/bvh_validation.cpp).
template <int W>
struct Best {
  double dist2 = inf;
  std::uint32_t prim = invalid_prim;
  LaneRef<W> at;

  /// Offers lane i of blk at its reference squared distance d2; true when it became the best.
  bool offer(const TriangleBlock<W>& blk, int i, double d2) {
    if (d2 < dist2 || (d2 == dist2 && blk.prim[i] < prim)) {
      dist2 = d2;
      prim = blk.prim[i];
      at = {&blk, i};
      return true;
    }
    return false;
  }

  /// The answer: the reference's closest point on the winning lane (the one scalar reference call of a query).
  ClosestPoint result(const DVec3& pd, float max_dist) const {
    if (at.block == nullptr) return ClosestPoint{};
    const Triangle t = lane_triangle(*at.block, at.lane);
    const TrianglePointD r = closest_point_on_triangle_d(pd, DVec3(t.v0), DVec3(t.v1), DVec3(t.v2));
    assert(r.dist2 == dist2);
    return to_closest_point(r, prim, max_dist);
  }
};

/// Nearest-first traversal; every lane that may beat the current best is decided by its reference distance (all
/// candidate lanes of a block in one double-SIMD call, simd/point_triangle_exact.hpp, bitwise the scalar
/// reference's). Exact as long as the float filters never exceed the reference by more than `slack` (see
/// closest_slack). `seed_bound` is an upper bound, up to float rounding far below the slack, of the distance from p
/// to some triangle of the scene (inf: none known), so the answer is never farther: the search starts bounded by it,
/// and every lane that could win or tie is still within the bound and decided. The rule is order-independent, so the
/// answer is the same for any seed bound. Writes the winning lane to `winner` (block null when nothing was found).
/// Without a seed bound the traversal is best-first (traverse_best_first: its first bound is loose, and depth-first
/// order would visit more), with one depth-first (traverse_nearest: cheaper per node, and the seed's bound is already
/// tight; best-first there cost the batch 3-4%). Either visits every block that could hold the answer or a tie.
template <int W>
ClosestPoint closest_eager(const BvhArrays<W>& a, const ClosestFrames<W>* frames, Vec3 p, float max_dist, float slack,
                           float seed_bound, LaneRef<W>& winner) {
  const DVec3 pd(p);
  Best<W> best;
  float bound = std::min(max_dist, seed_bound) + slack;
  float bound2 = bound * bound;
  auto tighten = [&] {
    bound = std::min(max_dist, float(std::sqrt(best.dist2))) + slack;
    bound2 = bound * bound;
  };
  auto decide = [&](const TriangleBlock<W>& blk, std::uint32_t bits) {
    alignas(64) double e2[W];
    exact_lane_distance2<W>(blk, pd, bits, e2);
    // Only the lanes that beat the best as it stands are offered (one test for the block, rarely true: most
    // candidates are ties around a closest corner), so no branch per candidate lane. The best
    // only improves while they are offered, so no other lane could have won.
    std::uint32_t below, equal;
    lanes_below_or_equal<W>(e2, bits, best.dist2, below, equal);
    std::uint32_t better = below | (equal & prims_below<W>(blk, best.prim));
    if (better == 0) return;
    for (; better != 0; better = simd::clear_first(better)) {
      const int i = simd::first_bit(better);
      best.offer(blk, i, e2[i]);
    }
    tighten();
  };
  if (!(seed_bound < inf)) {
    traverse_best_first<W>(a.nodes, a.blocks, frames_data(frames), p, bound2, [&](const TriangleBlock<W>& blk) {
      alignas(64) float d2[W];
      const std::uint32_t bits = candidate_lanes(blk, p, bound2, d2);
      if (bits != 0) decide(blk, bits);
    });
  } else {
    // Seeded (the batch): the blocks with candidates are queued without a branch on whether a block has any (a
    // data-dependent branch that waited on the whole float filter) and decided two at a time, so the traversal
    // runs on while the filter's verdict is still in flight; the bound then tightens up to one candidate block
    // later, which can only let more lanes through (a superset of the visits: the same answer). Flushing at 2 queued blocks measured best
    // (CPU time, bvh8 batch, armadillo, min of 40 calls x 15-20 alternating processes: 2 -2..-5%, 4 -2..-3%,
    // 8 slower; flushing every k leaf visits instead, a branch that does not wait on the filter, measured the same).
    constexpr int kPending = 2;
    struct Pending {
      const TriangleBlock<W>* blk;
      std::uint32_t bits;
    };
    Pending pending[kPending];
    int np = 0;
    auto flush = [&] {
      for (int k = 0; k < np; ++k) decide(*pending[k].blk, pending[k].bits);
      np = 0;
    };
    traverse_nearest<W>(a.nodes, a.blocks, frames_data(frames), p, bound2, [&](const TriangleBlock<W>& blk) {
      alignas(64) float d2[W];
      const std::uint32_t bits = candidate_lanes(blk, p, bound2, d2);
      pending[np] = {&blk, bits};
      np += int(bits != 0);
      if (np == kPending) flush();
    });
    flush();
  }
  winner = best.at;
  return best.result(pd, max_dist);
}

/// The winning triangles of a batch's last W queries (in Morton order, distinct prims), copied into one block, so
/// that one SIMD pass over their corners bounds the next query's answer from above (corner_bound): better than the
/// previous point's winner alone, since a Morton curve's neighbours are not always its predecessor.
/// The bound used to come from a seed lane, the held triangle with the nearest bounding box, decided first by the
/// scalar reference (which the query's answer then reused when the seed won, a quarter of the queries): the corner
/// bound needs no reference call and no branch, and starts looser by at most a triangle's size (armadillo, 8192
/// uniform points: the seed lane won 25% of the time). bvh8 batch, CPU time, min of 25 runs over 5 alternating
/// processes: sphere20k -7.6%, armadillo -6.7%, overlap -0.7%. Only a bound: any gives the same answers.
template <int W>
class SeedRing {
 public:
  SeedRing() {
    for (int i = 0; i < W; ++i) held_.prim[i] = invalid_prim;  // padding lanes; their vertices (0) stay finite
  }

  /// Remembers a query's winner (none: block null), replacing the oldest one held.
  void add(LaneRef<W> w) {
    if (w.block == nullptr) return;
    const TriangleBlock<W>& b = *w.block;
    const int j = w.lane;
    // Held already (one SIMD test; padding lanes hold invalid_prim, which no real lane has).
    const simd::vint<W> prim(static_cast<std::int32_t>(b.prim[j]));
    if (simd::movemask<W>(simd::as_fmask<W>(simd::load_int<W>(held_.prim) == prim)) != 0) return;
    const int i = next_;
    next_ = (next_ + 1) % W;
    held_.v0_x[i] = b.v0_x[j], held_.v0_y[i] = b.v0_y[j], held_.v0_z[i] = b.v0_z[j];
    held_.v1_x[i] = b.v1_x[j], held_.v1_y[i] = b.v1_y[j], held_.v1_z[i] = b.v1_z[j];
    held_.v2_x[i] = b.v2_x[j], held_.v2_y[i] = b.v2_y[j], held_.v2_z[i] = b.v2_z[j];
    held_.prim[i] = b.prim[j];
  }

  /// The distance from p to the nearest corner of a held triangle (inf while nothing is held): an upper bound of the
  /// distance from p to the scene, since a corner is a point of its triangle. In float: each squared distance is a
  /// sum of three rounded squares of rounded differences, within a relative 6 u (u = 2^-24) of the exact one, so the
  /// bound differs from the exact corner distance by at most ~3 u of it, and that distance is at most
  /// |p| + |corner| <= 2 sqrt(3) m (m: the largest coordinate magnitude of p and the tree, closest_slack_at), so by at
  /// most ~11 u m: far inside the traversal's slack of 1024 ulp (2048 u) of m, which the bound is widened by.
  float corner_bound(Vec3 p) const {
    using V = simd::vfloat<W>;
    using simd::load;
    const V px(p.x), py(p.y), pz(p.z);
    auto corner2 = [&](const float* x, const float* y, const float* z) {
      const V dx = px - load<W>(x), dy = py - load<W>(y), dz = pz - load<W>(z);
      return dx * dx + dy * dy + dz * dz;
    };
    const V d2 = simd::min<W>(simd::min<W>(corner2(held_.v0_x, held_.v0_y, held_.v0_z),
                                           corner2(held_.v1_x, held_.v1_y, held_.v1_z)),
                              corner2(held_.v2_x, held_.v2_y, held_.v2_z));
    const auto padding = simd::as_fmask<W>(simd::load_int<W>(held_.prim) == simd::vint<W>(-1));
    return std::sqrt(simd::reduce_min<W>(simd::select<W>(padding, V(inf), d2)));
  }

 private:
  TriangleBlock<W> held_{};
  int next_ = 0;
};

/// 30-bit Morton code of p (10 bits per axis) in the box lo + [0, 1 / inv_extent] (in double: no overflow for
/// any finite input; points outside the box, or NaN offsets of a degenerate box, clamp).
inline std::uint32_t morton_code(Vec3 p, const DVec3& lo, const DVec3& inv_extent) {
  auto spread = [](double t) {
    std::uint32_t x = t > 0.0 ? std::uint32_t(std::min(t, 1.0) * 1023.0) : 0u;
    x = (x | (x << 16)) & 0x030000FFu;
    x = (x | (x << 8)) & 0x0300F00Fu;
    x = (x | (x << 4)) & 0x030C30C3u;
    return (x | (x << 2)) & 0x09249249u;
  };
  return spread((p.x - lo.x) * inv_extent.x) | spread((p.y - lo.y) * inv_extent.y) << 1 |
         spread((p.z - lo.z) * inv_extent.z) << 2;
}

/// Indices of the finite points, sorted along a Morton curve over their bounding box (ties by index). Run on the
/// caller's threads (inside with_threads): the box and the codes in parallel, the radix sort serial (O(n)). Every
/// step is exact or per point (box min/max, codes) and the sort is stable (ties by index), so the order is the same
/// for any thread count or chunking.
std::vector<std::uint32_t> morton_order(std::span<const Vec3> points) {
  constexpr std::size_t grain = 2048;
  const std::size_t n = points.size();
  // Box of the finite points, from per-chunk boxes (empty ones skipped: growing by an empty box would poison it).
  const std::size_t chunks = (n + grain - 1) / grain;
  std::vector<Aabb> part(chunks);
  parallel_for(chunks, 1, [&](std::size_t begin, std::size_t end) {
    for (std::size_t c = begin; c < end; ++c)
      for (std::size_t i = c * grain; i < std::min(n, (c + 1) * grain); ++i)
        if (is_finite(points[i])) part[c].grow(points[i]);
  });
  Aabb box;
  for (const Aabb& b : part)
    if (!b.is_empty()) box.grow(b);
  if (box.is_empty()) return {};
  // Codes, with a code above every Morton code for the non-finite points, so they sort last and are dropped.
  constexpr std::uint32_t no_code = 0xFFFFFFFFu;
  const DVec3 lo(box.lo), hi(box.hi);
  auto inv = [](double extent) { return extent > 0.0 ? 1.0 / extent : 0.0; };  // a flat box: one code per axis
  const DVec3 inv_extent{inv(hi.x - lo.x), inv(hi.y - lo.y), inv(hi.z - lo.z)};
  std::vector<std::uint32_t> code(n);
  parallel_for(n, grain, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i)
      code[i] = is_finite(points[i]) ? morton_code(points[i], lo, inv_extent) : no_code;
  });
  // Stable LSD radix sort of the indices by code, 3 passes of 11 bits (ties keep index order): O(n), against
  // std::sort's 2.3% of a one-thread batch of 8192 points (armadillo, perf).
  constexpr int bits = 11;
  constexpr std::uint32_t buckets = 1u << bits;
  std::vector<std::uint32_t> order(n), scratch(n), count(buckets);
  for (std::size_t i = 0; i < n; ++i) order[i] = std::uint32_t(i);
  for (int shift = 0; shift < 32; shift += bits) {
    std::fill(count.begin(), count.end(), 0u);
    for (std::size_t i = 0; i < n; ++i) ++count[(code[i] >> shift) & (buckets - 1)];
    std::uint32_t sum = 0;
    for (std::uint32_t& c : count) sum += std::exchange(c, sum);  // exclusive prefix sums: each bucket's start
    for (std::size_t k = 0; k < n; ++k) {
      const std::uint32_t i = order[k];
      scratch[count[(code[i] >> shift) & (buckets - 1)]++] = i;
    }
    order.swap(scratch);
  }
  std::size_t finite = n;
  while (finite > 0 && code[order[finite - 1]] == no_code) --finite;
  order.resize(finite);
  return order;
}

}  // namespace

template <int W>
ClosestPoint BvhScene<W>::closest_point(Vec3 p, float max_dist) const {
  // Nothing to find: no finite triangle, a non-finite point, or a NaN / negative range.
  if (arrays_.nodes.empty() || !is_finite(p) || !(max_dist >= 0.0f)) return ClosestPoint{};
  LaneRef<W> winner;
  return closest_eager(arrays_, closest_frames(), p, max_dist, closest_slack(arrays_.nodes[0], p), inf, winner);
}

// Spatially coherent batch: consecutive points along a Morton curve are close, so the recent points' winning
// triangles are near the current answer (a tight first bound from their nearest corner, SeedRing: fewer candidate
// blocks) and the nodes and blocks they touched are still in cache. The answers are the single query's, bitwise (see
// closest_eager).
template <int W>
void BvhScene<W>::closest_points(std::span<const Vec3> points, std::span<ClosestPoint> out, float max_dist,
                                 const QueryOptions& options) const {
  if (arrays_.nodes.empty() || !(max_dist >= 0.0f) || points.size() > UINT32_MAX)
    return SceneImpl::closest_points(points, out, max_dist, options);
  std::fill(out.begin(), out.end(), ClosestPoint{});  // non-finite points stay "not found"
  with_threads(options.threads, [&] {
    const ClosestFrames<W>* frames = closest_frames();  // computed on the first query, on these threads
    const std::vector<std::uint32_t> order = morton_order(points);
    // The points gathered in that order: the queries then read them in sequence (the scattered reads all overlap
    // here instead of each stalling its query; armadillo, perf: 2-3% of a batch's time waited on the point's load).
    std::vector<Vec3> sorted(order.size());
    parallel_for(order.size(), 2048, [&](std::size_t begin, std::size_t end) {
      for (std::size_t k = begin; k < end; ++k) sorted[k] = points[order[k]];
    });
    const float slack_scale = closest_slack_scale(arrays_.nodes[0]);  // the tree's part of the slack, once
    parallel_for(order.size(), 256, [&](std::size_t begin, std::size_t end) {
      SeedRing<W> recent;
      for (std::size_t k = begin; k < end; ++k) {
        const Vec3 p = sorted[k];
        LaneRef<W> winner;
        const float slack = closest_slack_at(slack_scale, p);
        out[order[k]] = closest_eager(arrays_, frames, p, max_dist, slack, recent.corner_bound(p), winner);
        recent.add(winner);
      }
    });
  });
}

template <int W>
void BvhScene<W>::triangles_within(Vec3 p, float radius, std::vector<std::uint32_t>& out) const {
  const auto& nodes = arrays_.nodes;
  if (nodes.empty() || !is_finite(p) || !(radius >= 0.0f)) return;
  const float bound = radius + closest_slack(nodes[0], p);
  const float bound2 = bound * bound;
  traverse_nearest<W>(nodes, arrays_.blocks, frames_data(closest_frames()), p, bound2, [&](const TriangleBlock<W>& blk) {
    alignas(64) float d2[W];
    for (std::uint32_t bits = candidate_lanes(blk, p, bound2, d2); bits != 0; bits = simd::clear_first(bits)) {
      const int i = simd::first_bit(bits);
      const Triangle t = lane_triangle(blk, i);
      if (closest_point_on_triangle(p, t.v0, t.v1, t.v2).distance <= radius) out.push_back(blk.prim[i]);
    }
  });
}

template ClosestPoint BvhScene<4>::closest_point(Vec3, float) const;
template ClosestPoint BvhScene<8>::closest_point(Vec3, float) const;
template void BvhScene<4>::closest_points(std::span<const Vec3>, std::span<ClosestPoint>, float,
                                          const QueryOptions&) const;
template void BvhScene<8>::closest_points(std::span<const Vec3>, std::span<ClosestPoint>, float,
                                          const QueryOptions&) const;
template void BvhScene<4>::triangles_within(Vec3, float, std::vector<std::uint32_t>&) const;
template void BvhScene<8>::triangles_within(Vec3, float, std::vector<std::uint32_t>&) const;

}  // namespace mq::detail
