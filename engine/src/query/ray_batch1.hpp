#pragma once
// The single-ray batch loop: the rays of a chunk one after another, each traced by the fast pass of the one-ray
// kernel (trace1_step, ray_single.hpp) inlined into the loop, with its per-ray constants in locals and one stack
// for the whole chunk. On a cache-resident tree a camera ray visits about 3 nodes and 1 triangle block
// (sphere20k, BVH8), so the fixed cost around the traversal (a call per ray, the ray's constants stored to
// memory and read back, the stack frame of the pass) was a third of its instructions.
//
// Only the common case runs here: valid rays whose box test takes the fast (FMA) form, in the fast pass. An
// invalid ray (NaN, inf, zero direction, tmin > tmax: a miss that reads no node), a ray that needs the robust box
// form, or one that meets an uncertain leaf lane (TracePass::uncertain) or a tree deeper than the
// stack is handed to `slow`, the per-ray kernel, which answers it from scratch. Each answer is exactly the one-ray
// kernel's: the same steps in the same order.
#include <cstddef>
#include <cstdint>

#include "query/ray_single.hpp"
#include "query/ray_single_setup.hpp"

namespace mq::detail {

/// Traces rays[first, last) of `rays` one at a time. For each ray i, calls either done(i, hit) with its answer
/// (AnyHit: hit.is_hit() means occluded; t, u, v mean nothing) or slow(i), which must answer ray i with the per-ray
/// kernel. Calls come in ray order.
template <int W, bool AnyHit, class Done, class Slow>
void trace_batch1(const BvhArrays<W>& bvh, const Ray* rays, std::size_t first, std::size_t last, Done&& done,
                  Slow&& slow) {
  const WideNode<W>* nodes = bvh.nodes.data();
  const TriangleBlock<W>* blocks = bvh.blocks.data();
  if (bvh.nodes.empty()) {
    for (std::size_t i = first; i < last; ++i) done(i, Hit{});
    return;
  }
  StackEntry stack[stack_capacity<W>];
  for (std::size_t i = first; i < last; ++i) {
    const Ray& ray = rays[i];
    NodeRayV<W> nr;
    if (!make_fast_node_ray<W>(ray, nr)) [[unlikely]] {  // invalid or robust-form: the per-ray kernel
      slow(i);
      continue;
    }
    // The root's box test, up front: a ray that misses all its children is answered without the triangle setup
    // (camera rays beside the mesh); otherwise the first step continues from it (trace1_descend).
    simd::vfloat<W> root_tnear;
    const std::uint32_t root_mask = intersect_node<W, false>(nodes[0], nr, nr.tmax, root_tnear);
    if (root_mask == 0) {
      done(i, Hit{});
      continue;
    }
    // The watertight setup now, branch-free (ray_single_setup.hpp): it overlaps the first node loads.
    EagerWatertightRay<W> tri(ray);
    int sp = 0;
    std::uint32_t cur;
    float tfar = nr.tmax;
    Hit best;
    // From an empty stack the root's children always fit (stack_capacity >= W): the result is `running`.
    TracePass p = trace1_descend<W, AnyHit>(nodes, blocks, nodes[0], root_mask, root_tnear, stack, sp, cur);
    while (p == TracePass::running)
      p = trace1_step<W, AnyHit, false, false>(nodes, blocks, nr, tri, stack, sp, cur, tfar, best);
    if (p == TracePass::complete) [[likely]]
      done(i, best);
    else
      slow(i);
  }
}

}  // namespace mq::detail
