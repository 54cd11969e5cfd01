#pragma once
// Single-ray traversal of a batch with K rays in flight: the steps of K independent rays (trace1_step, one node or
// leaf each) alternate, and after each step the node or leaf that ray visits next is prefetched, so its cache
// misses overlap the other rays' work instead of stalling the core. Incoherent rays on a tree larger than the
// caches wait on memory for most of their time; one ray alone leaves the core idle during each dependent load.
// This is the "asynchronous memory access chaining" idea (Kocberber et al. 2015, "Asynchronous Memory Access
// Chaining", VLDB) applied to BVH traversal. Each ray's answer is exactly that of the one-ray kernel: the same
// steps in the same order, only interleaved with other rays'. The batch calls use it for incoherent rays on trees
// larger than the caches (ray_kernels.cpp), where it measured 1.5-2x faster than one ray at a time.
//
// Only the common case runs interleaved: valid rays whose box test takes the fast (FMA) form, in the fast pass.
// A ray that needs the robust box form, meets an uncertain leaf lane (TracePass::uncertain) or a tree deeper than
// the stack is handed to `slow`, the per-ray kernel, which answers it from scratch.
#include <cstddef>
#include <cstdint>
#include <memory>

#include "query/ray_single.hpp"

namespace mq::detail {

namespace interleaved_detail {

/// One ray in flight: its constants, its stack and where its traversal is.
template <int W>
struct InFlightRay {
  InFlightRay() {}  // the stack needs no initialisation; nr and tri are constructed per ray
  ~InFlightRay() {}  // both trivially destructible
  InFlightRay(const InFlightRay&) = delete;
  InFlightRay& operator=(const InFlightRay&) = delete;

  union {
    NodeRayV<W> nr;
  };
  union {
    LazyWatertightRay<W> tri;  // self-referential once set up: never moved
  };
  int sp;
  std::uint32_t cur;  // the node or leaf to visit next
  float tfar;
  Hit best;
  std::size_t index;
  StackEntry stack[stack_capacity<W>];
};

/// Starts loading all that the next step of a ray reads: a whole node, or every line of a leaf's blocks (a
/// leaf of several blocks is read at once, unlike a pushed child, whose load only needs a head start). Measured on
/// armadillo_s2 random rays (8 in flight; our/Embree CPU time): the first 4 lines of the first block only: closest
/// 1.24-1.39, any hit 1.14-1.39; the whole leaf: 1.43-1.54, 1.65-1.80.
template <int W>
[[gnu::always_inline]] inline void prefetch_next(const WideNode<W>* nodes, const TriangleBlock<W>* blocks,
                                                 std::uint32_t ref) {
  if (ChildRef::is_inner(ref)) {
    single_detail::prefetch_child<W>(nodes, blocks, ref);
    return;
  }
  const char* p = reinterpret_cast<const char*>(blocks + ChildRef::first_block(ref));
  const std::size_t bytes = ChildRef::block_count(ref) * sizeof(TriangleBlock<W>);
  for (std::size_t b = 0; b < bytes; b += 64) __builtin_prefetch(p + b);
}

}  // namespace interleaved_detail

/// Traces rays[first, last) of `rays` with K rays in flight. For each ray i, calls either done(i, hit) with its
/// answer (AnyHit: hit.is_hit() means occluded; t, u, v mean nothing) or slow(i), which must answer ray i with the
/// per-ray kernel. The calls come in no particular order.
template <int W, bool AnyHit, int K, class Done, class Slow>
void trace_interleaved(const BvhArrays<W>& bvh, const Ray* rays, std::size_t first, std::size_t last, Done&& done,
                       Slow&& slow) {
  using interleaved_detail::InFlightRay;
  static_assert(K >= 1 && K <= 16);
  const WideNode<W>* nodes = bvh.nodes.data();
  const TriangleBlock<W>* blocks = bvh.blocks.data();
  if (bvh.nodes.empty()) {
    for (std::size_t i = first; i < last; ++i) done(i, Hit{});
    return;
  }
  InFlightRay<W> lane[K];
  std::size_t next = first;
  // Puts the next ray that needs the interleaved traversal into lane l; false when the range is exhausted.
  auto start = [&](InFlightRay<W>& l) {
    while (next < last) {
      const std::size_t i = next++;
      const NodeRay n = make_node_ray<W>(rays[i]);
      if (!n.valid) {
        done(i, Hit{});
        continue;
      }
      if (n.robust) {
        slow(i);
        continue;
      }
      ::new (static_cast<void*>(&l.nr)) NodeRayV<W>(n, std::false_type{});
      ::new (static_cast<void*>(&l.tri)) LazyWatertightRay<W>(rays[i]);
      l.sp = 0;
      l.cur = ChildRef::make_inner(0);
      l.tfar = n.tmax;
      l.best = Hit{};
      l.index = i;
      return true;
    }
    return false;
  };
  bool active[K];
  int live = 0;
  for (int k = 0; k < K; ++k) live += (active[k] = start(lane[k])) ? 1 : 0;
  while (live > 0) {
    for (int k = 0; k < K; ++k) {
      if (!active[k]) continue;
      InFlightRay<W>& l = lane[k];
      const TracePass p = trace1_step<W, AnyHit, false, false>(nodes, blocks, l.nr, l.tri, l.stack, l.sp, l.cur,
                                                                 l.tfar, l.best);
      if (p == TracePass::running) {
        interleaved_detail::prefetch_next<W>(nodes, blocks, l.cur);
        continue;
      }
      if (p == TracePass::complete)
        done(l.index, l.best);
      else
        slow(l.index);  // uncertain lane or stack overflow: the per-ray kernel redoes the ray
      active[k] = start(l);
      if (!active[k]) --live;
    }
  }
}

}  // namespace mq::detail
