#pragma once
// Single-ray SIMD traversal of a W-wide BVH: closest hit and any hit.
//
// Each step tests all W children of a node at once (ray_node_test.hpp). Closest hit: the children hit are ordered
// by entry distance and pushed far to near with that distance, so a popped entry farther than the current hit is
// skipped (Embree kernels/bvh/bvh_traverser1.h; pbrt-v4 BVHAggregate::Intersect is the scalar shape). Fast paths:
// no child hit (pop) and exactly one (descend, no push); two are ordered by masks and three or four by
// compare-exchange networks on packed (t, ref) keys, all without branches (which child is nearer is a coin toss
// for incoherent rays). Any hit: exit at the first hit, descending into the
// FARTHEST child hit first (the others pushed unsorted). Measured (BVH8, 2^16 bench rays; blocks tested per ray,
// lane order / all sorted farthest first / farthest only): shadow rays sphere20k 4.56 / 3.27 / 3.26, armadillo
// 4.42 / 2.78 / 2.77; random rays sphere20k 1.75 / 1.73 / 1.76, armadillo 0.98 / 0.94 / 0.97 (the full sort costs
// more time than it saves there). A ray leaving a surface (shadow, occlusion rays) first meets the boxes around
// its own origin, whose triangles it cannot hit; the far boxes are where an occluder is. A pushed
// child is prefetched (its node, or its leaf's first lines), so its load overlaps the work on the other subtree.
// Leaves are intersected W triangles at a time (watertight_simd.hpp). The loop body is trace1_step (one node or
// leaf), so the interleaved batch kernel (ray_interleaved.hpp) runs exactly the same steps for each of its rays.
//
// Ties: a hit replaces the current one when t is smaller, or equal with a smaller prim id -- the naive baseline's
// rule -- so the answer does not depend on the traversal order. Culling is therefore strict (entries at exactly
// the current t are still visited).
#include <algorithm>
#include <bit>
#include <cstdint>

#include "bvh/bvh_scene.hpp"
#include "query/ray_node_test.hpp"
#include "query/watertight_simd.hpp"

namespace mq::detail {

/// One traversal stack entry: a child reference and its entry distance. 8 bytes.
struct StackEntry {
  std::uint32_t ref;
  float t;
};

/// Stack capacity of the single-ray kernels: a node pushes at most W - 1 entries, so this covers trees of depth
/// 128 (the builder bounds depth by 64 + log2(n)). A deeper tree (e.g. a crafted file) is detected before any
/// push could overflow, and the ray is answered by the scalar reference instead.
template <int W>
inline constexpr int stack_capacity = 128 * (W - 1) + W;

namespace single_detail {

/// Sorts stack[begin, end) so the nearest entry ends on top (descending t). Insertion sort: n <= W <= 8.
inline void sort_far_to_near(StackEntry* first, StackEntry* last) {
  for (StackEntry* i = first + 1; i < last; ++i) {
    const StackEntry e = *i;
    StackEntry* j = i;
    for (; j > first && (j - 1)->t < e.t; --j) *j = *(j - 1);
    *j = e;
  }
}

/// A stack entry as one integer that orders entries by t (then ref) when t >= 0, as entry distances are for
/// tmin >= 0: non-negative floats order as their bit patterns. A negative t only orders differently, which costs
/// time, not correctness (answers do not depend on the visiting order).
[[gnu::always_inline]] inline std::uint64_t entry_key(std::uint32_t ref, float t) {
  return (std::uint64_t{std::bit_cast<std::uint32_t>(t)} << 32) | ref;
}
[[gnu::always_inline]] inline StackEntry entry_of(std::uint64_t key) {
  return {static_cast<std::uint32_t>(key), std::bit_cast<float>(static_cast<std::uint32_t>(key >> 32))};
}
/// Puts the larger key first (far to near), without a branch.
[[gnu::always_inline]] inline void compare_exchange(std::uint64_t& a, std::uint64_t& b) {
  const std::uint64_t hi = a > b ? a : b, lo = a > b ? b : a;
  a = hi;
  b = lo;
}

/// The lane of `hit` (not empty) with the largest tnear (the lowest such lane on ties). Hit lanes are never NaN
/// (their box test compared true); should none equal the maximum anyway, the lowest hit lane is returned.
template <int W>
[[gnu::always_inline]] inline int farthest_lane(const simd::vfloat<W>& tnear, std::uint32_t hit) {
  using namespace simd;
  const vfloat<W> t = select<W>(mask_from_bits<W>(hit), tnear, vfloat<W>(-inf));
  const std::uint32_t at_max = movemask<W>(t == vfloat<W>(reduce_max<W>(t))) & hit;
  return first_bit(at_max != 0 ? at_max : hit);
}

/// Closest hit among the lanes in h.mask, merged into `best` by the tie rule.
template <int W>
inline void merge_block_hits(const BlockHits<W>& h, const TriangleBlock<W>& block, Hit& best) {
  alignas(64) float ts[W];
  simd::store<W>(ts, h.t);
  for (std::uint32_t m = h.mask; m; m = simd::clear_first(m)) {
    const int i = simd::first_bit(m);
    const float t = ts[i];
    const std::uint32_t prim = block.prim[i];
    if (t < best.t || (t == best.t && prim < best.prim)) {
      best.t = t;
      best.prim = prim;
      best.u = h.u(i);
      best.v = h.v(i);
    }
  }
}

/// Starts loading what a stacked child will read when popped: its node, or its leaf's first triangle block.
template <int W>
[[gnu::always_inline]] inline void prefetch_child(const WideNode<W>* nodes, const TriangleBlock<W>* blocks,
                                                  std::uint32_t ref) {
  // A fixed count of cache lines (unrolled, no loop): all of a node, or the first lines of a block's vertex
  // arrays; the rest of the block follows by itself.
  const bool inner = ChildRef::is_inner(ref);
  const char* p = inner ? reinterpret_cast<const char*>(nodes + ChildRef::node_index(ref))
                        : reinterpret_cast<const char*>(blocks + ChildRef::first_block(ref));
  constexpr int lines = static_cast<int>(std::min(sizeof(WideNode<W>), sizeof(TriangleBlock<W>)) / 64);
  for (int b = 0; b < lines; ++b) __builtin_prefetch(p + 64 * b);
  // A leaf's block also ends with its prim ids, which the block test reads first (its valid-lane mask): that line
  // too (for a node, the line of its first lane again, which costs nothing).
  constexpr int tail = static_cast<int>(sizeof(TriangleBlock<W>) / 64) - 1;
  if constexpr (tail >= lines) __builtin_prefetch(p + (inner ? 0 : 64 * tail));
}

}  // namespace single_detail

/// What one traversal pass ended with.
enum class TracePass {
  complete,        ///< `best` is the answer
  stack_overflow,  ///< the tree is deeper than the stack allows (`best` incomplete)
  uncertain,       ///< Careful = false only: a leaf lane needs the exact fallback; redo the ray with Careful = true
  running,         ///< trace1_step only: `cur` holds the next node or leaf to visit
};

/// The inner-node half of trace1_step: `mask` (not empty) and `tnear` are the ray's box test on the children of
/// `node`; descends into one child hit (sets `cur`) and pushes the others, nearest on top (any hit: farthest
/// first). Returns running, or stack_overflow when the pushes would not fit. The batch loop (ray_batch1.hpp)
/// also calls it on the root, whose box test it made up front.
template <int W, bool AnyHit>
[[gnu::always_inline]] inline TracePass trace1_descend(const WideNode<W>* nodes, const TriangleBlock<W>* blocks,
                                                       const WideNode<W>& node, std::uint32_t mask,
                                                       const simd::vfloat<W>& tnear, StackEntry* stack, int& sp,
                                                       std::uint32_t& cur) {
  using namespace simd;
  const int first = first_bit(mask);
  mask = clear_first(mask);
  if (mask == 0) {  // one child: descend without touching the stack
    cur = node.child[first];
    return TracePass::running;
  }
  if (sp + W > stack_capacity<W>) return TracePass::stack_overflow;
  alignas(64) float tn[W];
  store<W>(tn, tnear);
  const int second = first_bit(mask);
  mask = clear_first(mask);
  if (mask == 0) {  // two children: descend into the nearer (any hit: the farther), push the other
    // Without a branch (which entry is nearer is a coin toss on incoherent rays): masks select the pair.
    const float t_a = tn[first], t_b = tn[second];
    const std::uint32_t c_a = node.child[first], c_b = node.child[second];
    // Both children start loading now, before the compare picks the one to descend into.
    single_detail::prefetch_child<W>(nodes, blocks, c_a);
    single_detail::prefetch_child<W>(nodes, blocks, c_b);
    const bool swap = AnyHit ? t_b > t_a : t_b < t_a;
    const std::uint32_t m = 0u - static_cast<std::uint32_t>(swap);
    const std::uint32_t c_next = c_a ^ ((c_a ^ c_b) & m), c_later = c_next ^ c_a ^ c_b;
    const std::uint32_t ta_bits = std::bit_cast<std::uint32_t>(t_a), tb_bits = std::bit_cast<std::uint32_t>(t_b);
    const float t_later = std::bit_cast<float>(tb_bits ^ ((ta_bits ^ tb_bits) & m));
    stack[sp++] = {c_later, t_later};
    cur = c_next;
    return TracePass::running;
  }
  if constexpr (AnyHit) {
    // Three or more: descend into the farthest, push the others unsorted (sorting them costs more time
    // than the order saves on random rays; the farthest first is what pays on shadow rays). Three and four:
    // the farthest by compare-exchanges on packed (t, ref) keys (no reduction on the critical path).
    const int third = first_bit(mask);
    const std::uint32_t rest = clear_first(mask);
    if (rest == 0 || clear_first(rest) == 0) {
      std::uint64_t s0 = single_detail::entry_key(node.child[first], tn[first]);
      std::uint64_t s1 = single_detail::entry_key(node.child[second], tn[second]);
      std::uint64_t s2 = single_detail::entry_key(node.child[third], tn[third]);
      single_detail::prefetch_child<W>(nodes, blocks, node.child[first]);
      single_detail::prefetch_child<W>(nodes, blocks, node.child[second]);
      single_detail::prefetch_child<W>(nodes, blocks, node.child[third]);
      single_detail::compare_exchange(s0, s1);
      single_detail::compare_exchange(s0, s2);
      if (rest != 0) {
        const int fourth = first_bit(rest);
        std::uint64_t s3 = single_detail::entry_key(node.child[fourth], tn[fourth]);
        single_detail::prefetch_child<W>(nodes, blocks, node.child[fourth]);
        single_detail::compare_exchange(s0, s3);
        stack[sp++] = single_detail::entry_of(s3);
      }
      stack[sp++] = single_detail::entry_of(s1);
      stack[sp++] = single_detail::entry_of(s2);
      cur = static_cast<std::uint32_t>(s0);
      return TracePass::running;
    }
    const std::uint32_t hit = (1u << first) | (1u << second) | mask;
    const int far = single_detail::farthest_lane<W>(tnear, hit);
    for (std::uint32_t m = hit & ~(1u << far); m; m = clear_first(m)) {
      const int i = first_bit(m);
      stack[sp++] = {node.child[i], tn[i]};
      single_detail::prefetch_child<W>(nodes, blocks, node.child[i]);
    }
    cur = node.child[far];
    return TracePass::running;
  }
  // Three or more: sort by entry distance, nearest on top. Three and four (nearly all such nodes) by
  // branch-free compare-exchange networks on packed keys (single_detail::entry_key), more by insertion.
  const int third = first_bit(mask);
  mask = clear_first(mask);
  const std::uint64_t k0 = single_detail::entry_key(node.child[first], tn[first]);
  const std::uint64_t k1 = single_detail::entry_key(node.child[second], tn[second]);
  const std::uint64_t k2 = single_detail::entry_key(node.child[third], tn[third]);
  single_detail::prefetch_child<W>(nodes, blocks, node.child[first]);
  single_detail::prefetch_child<W>(nodes, blocks, node.child[second]);
  single_detail::prefetch_child<W>(nodes, blocks, node.child[third]);
  if (mask == 0) {
    std::uint64_t s[3] = {k0, k1, k2};
    single_detail::compare_exchange(s[0], s[1]);
    single_detail::compare_exchange(s[1], s[2]);
    single_detail::compare_exchange(s[0], s[1]);
    stack[sp++] = single_detail::entry_of(s[0]);
    stack[sp++] = single_detail::entry_of(s[1]);
    cur = single_detail::entry_of(s[2]).ref;
    return TracePass::running;
  }
  const int fourth = first_bit(mask);
  mask = clear_first(mask);
  const std::uint64_t k3 = single_detail::entry_key(node.child[fourth], tn[fourth]);
  single_detail::prefetch_child<W>(nodes, blocks, node.child[fourth]);
  if (mask == 0) {
    std::uint64_t s[4] = {k0, k1, k2, k3};
    single_detail::compare_exchange(s[0], s[1]);
    single_detail::compare_exchange(s[2], s[3]);
    single_detail::compare_exchange(s[0], s[2]);
    single_detail::compare_exchange(s[1], s[3]);
    single_detail::compare_exchange(s[1], s[2]);
    stack[sp++] = single_detail::entry_of(s[0]);
    stack[sp++] = single_detail::entry_of(s[1]);
    stack[sp++] = single_detail::entry_of(s[2]);
    cur = single_detail::entry_of(s[3]).ref;
    return TracePass::running;
  }
  StackEntry* base = stack + sp;
  stack[sp++] = single_detail::entry_of(k0);
  stack[sp++] = single_detail::entry_of(k1);
  stack[sp++] = single_detail::entry_of(k2);
  stack[sp++] = single_detail::entry_of(k3);
  for (; mask; mask = clear_first(mask)) {
    const int i = first_bit(mask);
    stack[sp++] = {node.child[i], tn[i]};
    single_detail::prefetch_child<W>(nodes, blocks, node.child[i]);
  }
  single_detail::sort_far_to_near(base, stack + sp);
  cur = stack[--sp].ref;
  return TracePass::running;
}

/// One step of a traversal pass: visits `cur` (a node: its children hit are pushed onto stack[0, sp) or descended
/// into; a leaf: its blocks are intersected, merging hits into `best` and lowering `tfar`, the inclusive culling
/// bound), then sets `cur` to the next entry to visit. Returns running, or how the pass ended. `tri`: the lazy
/// watertight setup (LazyWatertightRay<W>, or EagerWatertightRay<W> for Careful = false). trace1_pass loops
/// over it; the interleaved batch kernel (ray_interleaved.hpp) alternates the steps of several rays.
template <int W, bool AnyHit, bool Robust, bool Careful, class Tri>
[[gnu::always_inline]] inline TracePass trace1_step(const WideNode<W>* nodes, const TriangleBlock<W>* blocks,
                                                    const NodeRayV<W>& nr, Tri& tri,
                                                    StackEntry* stack, int& sp, std::uint32_t& cur,
                                                    float& tfar, Hit& best) {
  using namespace simd;
  if (ChildRef::is_inner(cur)) [[likely]] {
    const WideNode<W>& node = nodes[ChildRef::node_index(cur)];
    vfloat<W> tnear;
    const std::uint32_t mask = intersect_node<W, Robust>(node, nr, tfar, tnear);
    if (mask != 0) return trace1_descend<W, AnyHit>(nodes, blocks, node, mask, tnear, stack, sp, cur);
  } else {
    // Leaf: its triangle blocks, W triangles at a time.
    const std::uint32_t first = ChildRef::first_block(cur), count = ChildRef::block_count(cur);
    const WatertightRayV<W>& tr = tri.get();
    for (std::uint32_t b = first; b < first + count; ++b) {
      const BlockHits<W> h = intersect_block<W, AnyHit, Careful>(tr, blocks[b], tfar);
      if constexpr (AnyHit) {
        if (h.mask != 0) {
          best.prim = blocks[b].prim[first_bit(h.mask)];
          return TracePass::complete;
        }
      }
      if constexpr (!Careful) {
        if (h.uncertain != 0) return TracePass::uncertain;
      }
      if constexpr (!AnyHit) {
        if (h.mask == 0) continue;
        single_detail::merge_block_hits<W>(h, blocks[b], best);
        tfar = best.t;
      }
    }
  }
  // Pop the nearest entry that may still hold a closer (or tied) hit.
  for (;;) {
    if (sp == 0) return TracePass::complete;
    const StackEntry e = stack[--sp];
    if (AnyHit || e.t <= tfar) {
      cur = e.ref;
      return TracePass::running;
    }
  }
}

/// One traversal pass of a valid ray (NodeRay::valid) through the subtree `start`, merging its hits into `best`.
/// Careful = false is the fast pass: its loop contains no function call, so the compiler keeps the ray in
/// registers; it gives up (TracePass::uncertain) at the first leaf lane whose watertight edge signs need the
/// double fallback, which is rare (the ray passes within rounding error of an edge line). `best` then holds only
/// genuine hits, so the careful pass can start from it: merging the same hits again changes nothing.
template <int W, bool AnyHit, bool Robust, bool Careful>
TracePass trace1_pass(const BvhArrays<W>& bvh, const NodeRayV<W>& nr, LazyWatertightRay<W>& tri,
                      std::uint32_t start, Hit& best) {
  const WideNode<W>* nodes = bvh.nodes.data();
  const TriangleBlock<W>* blocks = bvh.blocks.data();
  StackEntry stack[stack_capacity<W>];
  int sp = 0;
  std::uint32_t cur = start;
  float tfar = AnyHit ? nr.tmax : std::min(nr.tmax, best.t);  // closest hit so far (inclusive bound)
  for (;;) {
    const TracePass p = trace1_step<W, AnyHit, Robust, Careful>(nodes, blocks, nr, tri, stack, sp, cur, tfar, best);
    if (p != TracePass::running) return p;
  }
}

/// Traces one valid ray (NodeRay::valid) through the subtree `start` (node 0 for the whole tree), merging its hits
/// into `best` (pass a miss to start fresh): the fast pass, then the careful one when the fast pass met an
/// uncertain lane. Returns false when the stack would have overflowed (then `best` is incomplete). AnyHit: stops
/// at the first hit, setting best.prim to its id (t, u, v then mean nothing).
template <int W, bool AnyHit, bool Robust>
bool trace1(const BvhArrays<W>& bvh, const NodeRayV<W>& nr, LazyWatertightRay<W>& tri, std::uint32_t start,
            Hit& best) {
  TracePass pass = trace1_pass<W, AnyHit, Robust, false>(bvh, nr, tri, start, best);
  if (pass == TracePass::uncertain) pass = trace1_pass<W, AnyHit, Robust, true>(bvh, nr, tri, start, best);
  return pass == TracePass::complete;
}

}  // namespace mq::detail
