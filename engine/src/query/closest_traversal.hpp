#pragma once
// Nearest-first traversal of a W-wide BVH around a point, shared by closest_point and triangles_within.
//
// At each inner node one SIMD test gives the squared distance from the point to all W child boxes; children
// farther than the current bound are culled, the rest are visited nearest first (the farther ones pushed with
// their distance, so a popped entry that the shrinking bound has overtaken is skipped without a node fetch; the
// order is computed without branches, simd/point_box_order.hpp). The order only affects speed, never the answer:
// every caller decides candidates with an order-independent rule.
// Always descending into the nearest child makes the first leaf reached the greedy nearest leaf, which gives a
// good first radius (fcpw, aggregates/mbvh.inl; Embree's closest_point tutorial does the same with its traverser).
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <span>

#include "bvh/triangle_block.hpp"
#include "bvh/wide_node.hpp"
#include "query/closest_frames.hpp"
#include "query/closest_stack.hpp"
#include "simd/point_box_distance.hpp"
#include "simd/point_box_order.hpp"

namespace mq::detail {

/// Extra distance added to every bound before culling a box or filtering a SIMD lane, so that float rounding in
/// the box and SIMD triangle distances can never cull a triangle whose scalar distance would win; results then
/// depend only on the scalar reference, as in the naive scene. Box distances are within a few ulp of the
/// coordinate magnitude m; the float triangle kernel overestimated most on slivers seen from near their plane (the
/// float normal of a sliver is inaccurate, so its inside test and plane distance were off): up to 1800 ulp * m,
/// beyond this slack, until thin triangles got a plane-free bound (simd/point_triangle_distance.hpp); since then
/// at most 4.7 ulp * m over 4.8M stress lanes (slivers of relative height 1e-7..1 in every corner order, scales
/// 1e-2..1e4, offsets 1e4). The slack is 1024 ulp * m (1.2e-4 m), which costs nothing measurable: typical query
/// distances are far larger. The absolute term 2^-60
/// (~8.7e-19) keeps every squared bound a normal float: squared distances below ~1e-38 are subnormal and lose
/// their relative precision, so distances under ~1e-19 are never culled and the reference decides them.
/// closest_slack_scale(root) is the tree's part of m (the largest coordinate magnitude of the root's child boxes),
/// the same for every query of a scene: closest_slack(root, p) == closest_slack_at(closest_slack_scale(root), p).
template <int W>
float closest_slack_scale(const WideNode<W>& root) {
  using V = simd::vfloat<W>;
  const auto valid = simd::as_fmask<W>(simd::load_int<W>(root.child) != simd::vint<W>(-1));
  const V lo = simd::max<W>(simd::max<W>(simd::abs<W>(simd::load<W>(root.lo_x)), simd::abs<W>(simd::load<W>(root.lo_y))),
                            simd::abs<W>(simd::load<W>(root.lo_z)));
  const V hi = simd::max<W>(simd::max<W>(simd::abs<W>(simd::load<W>(root.hi_x)), simd::abs<W>(simd::load<W>(root.hi_y))),
                            simd::abs<W>(simd::load<W>(root.hi_z)));
  return simd::reduce_max<W>(simd::select<W>(valid, simd::max<W>(lo, hi), V(0.0f)));
}

inline float closest_slack_at(float scale, Vec3 p) {
  const float m = std::max({std::fabs(p.x), std::fabs(p.y), std::fabs(p.z), scale});
  return 1024.0f * FLT_EPSILON * m + 0x1p-60f;
}

template <int W>
float closest_slack(const WideNode<W>& root, Vec3 p) {
  return closest_slack_at(closest_slack_scale(root), p);
}

/// Starts loading the node or first leaf block of `ref` (not empty) into cache (a hint; no effect on results).
/// Without a branch: both addresses are formed as integers and one picked, and as many lines as the larger of a
/// node and a block are prefetched (the node-or-leaf choice was a data-dependent branch: callgrind's branch
/// simulation put 6% of the bvh8 batch's conditional mispredicts on it, armadillo).
template <int W>
inline void prefetch_child(std::span<const WideNode<W>> nodes, std::span<const TriangleBlock<W>> blocks,
                           std::uint32_t ref) {
  const std::uintptr_t node_at = reinterpret_cast<std::uintptr_t>(nodes.data()) +
                                 std::uintptr_t(ChildRef::node_index(ref) & ~ChildRef::leaf_bit) * sizeof(WideNode<W>);
  const std::uintptr_t block_at = reinterpret_cast<std::uintptr_t>(blocks.data()) +
                                  std::uintptr_t(ChildRef::first_block(ref)) * sizeof(TriangleBlock<W>);
  const std::uintptr_t leaf = std::uintptr_t(0) - std::uintptr_t(ref >> 31);  // all ones for a leaf ref
  const char* at = reinterpret_cast<const char*>((block_at & leaf) | (node_at & ~leaf));
  constexpr std::size_t bytes = std::max(sizeof(TriangleBlock<W>), sizeof(WideNode<W>));
  for (std::size_t off = 0; off < bytes; off += 64) __builtin_prefetch(at + off);
}

/// The same visit contract as traverse_nearest (below: every leaf block whose box is within sqrt(bound2) of p, bound2
/// re-read after every leaf call), in best-first order: descend into the nearest hit child at once, the other hit
/// children join a frontier, and at a leaf (or when nothing is hit) continue from the frontier's nearest entry, until
/// it is beyond the bound. For queries without a first bound (the single-point API; the batch has its seed): there
/// the depth-first order spends its loose early bound on subtrees that a nearer leaf elsewhere would have culled
/// (armadillo, 8192 uniform points, per query: 8.9 blocks against 11.3). The frontier is scanned with SIMD at each
/// pop (ScanFrontier), since a binary heap's sift branches cost more than the visits they saved (+23% time).
template <int W, class Leaf>
void traverse_best_first(std::span<const WideNode<W>> nodes, std::span<const TriangleBlock<W>> blocks,
                         const ChildFrames<W>* frames, Vec3 p, const float& bound2, Leaf&& leaf) {
  using V = simd::vfloat<W>;
  ScanFrontier<W, 16 * W> front;
  std::uint32_t ref = ChildRef::make_inner(0);
  for (;;) {
    if (ChildRef::is_leaf(ref)) {
      const std::uint32_t first = ChildRef::first_block(ref), count = ChildRef::block_count(ref);
      for (std::uint32_t k = 0; k < count; ++k) leaf(blocks[first + k]);
    } else {
      const WideNode<W>& node = nodes[ChildRef::node_index(ref)];
      V d2v = point_box_distance2<W>(node, p);
      if (frames != nullptr) d2v = simd::max<W>(d2v, point_frames_distance2<W>(frames[ChildRef::node_index(ref)], p));
      const auto hit = simd::as_fmask<W>(simd::load_int<W>(node.child) != simd::vint<W>(-1)) & !(d2v > V(bound2));
      std::uint32_t bits = simd::movemask<W>(hit);
      // NaN distances (kept: never cull on doubt) order first, as 0.
      d2v = simd::select<W>(d2v == d2v, d2v, V(0.0f));
      if (bits != 0) {
        // Descend into the nearest child at once (no scan); the others join the frontier.
        const V masked = simd::select<W>(hit, d2v, V(inf));
        const int nearest = simd::first_bit(simd::movemask<W>(masked == V(simd::reduce_min<W>(masked))) & bits);
        alignas(64) float d2[W];
        simd::store<W>(d2, d2v);
        ref = node.child[nearest];
        for (bits &= ~(1u << nearest); bits != 0; bits = simd::clear_first(bits)) {
          const int i = simd::first_bit(bits);
          front.push(d2[i], node.child[i]);
        }
        continue;
      }
    }
    if (!front.pop_within(bound2, ref)) return;
    prefetch_child<W>(nodes, blocks, ref);
  }
}

/// Visits, nearest first, every leaf block whose box is within sqrt(bound2) of p; `bound2` may shrink while
/// `leaf(block)` runs (it is re-read after every call). `frames` (optional: null) are the tree's oriented slot bounds
/// (query/closest_frames.hpp, frames[n] for nodes[n]): a child is then culled on the larger of its box and frame
/// distances. Precondition: nodes is not empty, p is finite.
template <int W, class Leaf>
void traverse_nearest(std::span<const WideNode<W>> nodes, std::span<const TriangleBlock<W>> blocks,
                      const ChildFrames<W>* frames, Vec3 p, const float& bound2, Leaf&& leaf) {
  using V = simd::vfloat<W>;
  struct Entry {
    float d2;
    std::uint32_t ref;
  };
  // Room for W children plus the scratch slot W that culled children are written to.
  SlotStack<Entry, 32 * W, W + 1> stack;
  std::uint32_t ref = ChildRef::make_inner(0);
  for (;;) {
    // The leaf bit alone (is_leaf also tests for `empty`, a second branch: no empty ref is ever visited here).
    if ((ref & ChildRef::leaf_bit) != 0) {
      const std::uint32_t first = ChildRef::first_block(ref), count = ChildRef::block_count(ref);
      for (std::uint32_t k = 0; k < count; ++k) leaf(blocks[first + k]);
    } else {
      // All W child boxes in one test; keep the ones within the bound (NaN distances too: never cull on doubt).
      const WideNode<W>& node = nodes[ChildRef::node_index(ref)];
      V d2v = point_box_distance2<W>(node, p);
      // The oriented boxes keep out the neighbours whose axis-aligned boxes reach into the ball around a surface
      // (query/closest_frames.hpp; bvh8 batch, callgrind instructions: armadillo -14%, sphere20k -31%).
      if (frames != nullptr) d2v = simd::max<W>(d2v, point_frames_distance2<W>(frames[ChildRef::node_index(ref)], p));
      // Kept: within the bound, or NaN. Spelled as one compare or a NaN test (not the negation of d2v > bound2, a
      // longer chain of mask operations in xsimd's AVX2 batch_bool), since the next node's address waits on it.
      const V b2(bound2);
      const auto hit = simd::as_fmask<W>(simd::load_int<W>(node.child) != simd::vint<W>(-1)) &
                       ((d2v <= b2) | (d2v != d2v));
      const std::uint32_t bits = simd::movemask<W>(hit);
      if (bits != 0) {
        // Store every child at its near-to-far slot (culled ones in the scratch slot), with no data-dependent
        // branch; the nearest lands on top and is descended into at once, the others stay pushed with their
        // distance so that entries the shrinking bound overtakes are skipped without a node fetch.
        const int n = simd::popcount(bits);
        // A single child (a quarter of the expanded nodes, armadillo): descend, nothing to order or push.
        if (n == 1) {
          ref = node.child[simd::first_bit(bits)];
          continue;
        }
        alignas(64) std::int32_t slot[W];
        near_far_slots<W>(d2v, hit, n, slot);
        // The nearest child straight from the node (its lane from the smallest order key): the next node's address
        // then does not wait for the slots' stores and reloads.
        ref = node.child[nearest_lane<W>(d2v, hit)];
        alignas(64) float d2[W];
        simd::store<W>(d2, d2v);
        Entry* top = stack.slots();
        for (int i = 0; i < W; ++i) top[slot[i]] = Entry{d2[i], node.child[i]};
        // The second nearest is the likeliest next pop: start its cache misses now (armadillo, uniform points, CPU
        // time: -3.5% at 52K triangles, -10% at 832K; prefetching the third too gained nothing more).
        if (n > 1) prefetch_child<W>(nodes, blocks, top[n - 2].ref);
        stack.advance(std::size_t(n - 1));
        continue;
      }
    }
    // Pop the next entry the bound has not overtaken.
    for (;;) {
      if (stack.empty()) return;
      const Entry e = stack.pop();
      if (!(e.d2 > bound2)) {
        ref = e.ref;
        break;
      }
    }
  }
}

}  // namespace mq::detail
