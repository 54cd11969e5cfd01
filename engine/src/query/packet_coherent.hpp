#pragma once
// Coherent packet traversal: a packet whose rays share an octant and an axis permutation (camera rays in tiles)
// walks the tree as one unit, ordered and culled by its frustum -- the shape of Embree's intersectCoherent
// (kernels/bvh/bvh_intersector_hybrid.cpp).
//
// - Per node, one W-wide frustum test (packet_frustum.hpp) picks the children some ray may enter and gives each a
//   lower bound of every ray's entry distance; only those children get the per-ray box test (intersect_child_octant:
//   the single-ray kernel's own fast-form node test, lane by lane, with the planes the shared octant picks).
// - A child hit by some ray is pushed with that scalar bound and the rays that hit it (a 12-byte entry, instead of
//   P per-ray distances), sorted far to near by the bound. A popped entry keeps the rays whose current upper bound
//   reaches its bound: for a dropped ray every hit in the subtree lies strictly beyond its closest hit so far,
//   since the bound is below the ray's own widened entry distance.
// - Leaves reached by enough rays sharing an axis permutation are tested triangle by triangle against all of them
//   at once, the others ray by ray with the single-ray block test (packet_leaf.hpp); for any hit, subtrees with
//   very few rays left are finished with the single-ray kernel. Each path is bitwise the single-ray answer, and
//   the tie rule (smaller t, then smaller prim) makes the result independent of the visiting order.
#include <cstddef>
#include <cstdint>
#include <new>
#include <span>

#include "bvh/bvh_scene.hpp"
#include "query/packet_frustum.hpp"
#include "query/packet_leaf.hpp"
#include "query/packet_rays.hpp"
#include "query/ray_node_test.hpp"
#include "query/ray_single.hpp"
#include "query/watertight_simd.hpp"

namespace mq::detail::packet_detail {

/// A coherent traversal stack entry: a child, a lower bound of the entry distances of the packet's rays into it,
/// and the rays that hit its box. 12 bytes.
struct CoherentEntry {
  std::uint32_t ref;
  float t;
  std::uint32_t rays;
};

/// A subtree with at most this many active rays is finished ray by ray (single-ray kernel). Closest hit: never
/// (0): with the children prefetched as they are pushed, the packet's own node and leaf tests beat the single-ray
/// kernel even for one ray. Camera, BVH8 packet16, one thread, A/B in one process, CPU ms (min of 8-20, either
/// order), threshold 2 -> 0: armadillo 14.88-15.04 -> 14.78-14.85, armadillo_s2 29.2-29.5 -> 28.3-28.5,
/// armadillo_s4 74.6 -> 68.8; threshold 1 in between. Any hit keeps 2 (not measured again): below it the W-wide
/// frustum test plus one P-ray box test per child cost more than a single ray's node test per ray.
template <bool AnyHit>
inline constexpr int coherent_switch_threshold = AnyHit ? 2 : 0;

/// Starts loading all that a child hit by the packet will read: its whole node, or every triangle block of its
/// leaf (the leaf test's triangle culling reads the vertices of each block). Issued when the child is pushed, so
/// the loads of a packet's next children overlap each other and the work before their pop. Pays once the tree
/// outgrows the caches; camera, BVH8 packet16, one thread, A/B in one process, CPU ms (min of 6-12), without /
/// leaves only / leaves and nodes: armadillo_s2 (832K) 37.1 / 32.2 / 31.4, armadillo_s4 (13.3M) 118-125 /
/// 94-99 / 77-85; armadillo (52K, cache-resident) 16.0 / 16.2 / 16.1 (noise). Prefetching every frustum candidate
/// before the per-ray tests instead costs more than it hides (armadillo 15.5 -> 16.3-16.6, armadillo_s2 29.0 ->
/// 30.1): a seventh of the candidates are hit by no ray.
template <int W>
[[gnu::always_inline]] inline void prefetch_coherent_child(const WideNode<W>* nodes, const TriangleBlock<W>* blocks,
                                                           std::uint32_t ref) {
  const bool inner = ChildRef::is_inner(ref);
  const char* p = inner ? reinterpret_cast<const char*>(nodes + ChildRef::node_index(ref))
                        : reinterpret_cast<const char*>(blocks + ChildRef::first_block(ref));
  const std::size_t bytes = inner ? sizeof(WideNode<W>) : ChildRef::block_count(ref) * sizeof(TriangleBlock<W>);
  for (std::size_t b = 0; b < bytes; b += 64) __builtin_prefetch(p + b);
}

/// The bits of the L lanes of vector c within a P-bit ray mask.
template <int L>
inline std::uint32_t lane_bits(std::uint32_t mask, int c) {
  return (mask >> (c * L)) & (L == 32 ? ~0u : (1u << L) - 1u);
}

// GCC 12 bug 105593 (see simd/vfloat.hpp): the 16-lane intrinsics inlined into the coherent traversal trip
// -W(maybe-)uninitialized.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
/// Traces the packet rays `packet` (of rays[0, n), set up in `pk`) coherently. Preconditions: `frustum` was made
/// from pk for `packet` and is usable; hits[i] holds ray i's answer so far (a miss to start fresh) and pk.tfar its
/// upper bound. Returns false when the stack would overflow (hits are then incomplete).
template <int W, int P, bool AnyHit>
bool trace_coherent(const BvhArrays<W>& bvh, std::span<const Ray> rays, PacketRays<P>& pk, std::uint32_t packet,
                    const PacketFrustum<W>& frustum, Hit* hits) {
  using namespace simd;
  constexpr int L = PacketRays<P>::L, C = PacketRays<P>::C;
  using vl = vfloat<L>;
  const WideNode<W>* nodes = bvh.nodes.data();
  const TriangleBlock<W>* blocks = bvh.blocks.data();

  // Watertight setups, made when first needed: most packets of a camera reach no leaf (so the storage is left
  // uninitialized; ray i's entry is constructed when bit i of tri_ready is set).
  alignas(WatertightRay) unsigned char tri_storage[P * sizeof(WatertightRay)];
  WatertightRay* const tri = reinterpret_cast<WatertightRay*>(tri_storage);
  std::uint32_t tri_ready = 0;
  auto tri_of = [&](int i) -> const WatertightRay& {
    if (!((tri_ready >> i) & 1u)) {
      ::new (static_cast<void*>(tri + i)) WatertightRay(make_valid_watertight_ray(rays[i]));
      tri_ready |= 1u << i;
    }
    return tri[i];
  };
  PacketTriangleRays<P> tr;  // the packet-wide one, for the rays sharing the first ray's axis permutation
  bool tr_ready = false;

  std::uint32_t done = 0;  // any hit: rays known to be occluded
  float tfar_max = -inf;   // the largest upper bound of the rays still searching (bounds the frustum test)
  auto refresh_tfar_max = [&] {
    tfar_max = -inf;
    for (int c = 0; c < C; ++c) {
      const vmask<L> in = mask_from_bits<L>(lane_bits<L>(packet & ~done, c));
      tfar_max = std::max(tfar_max, reduce_max<L>(select<L>(in, pk.tfar[c], vl(-inf))));
    }
  };
  refresh_tfar_max();
  // The rays of `mask` whose upper bound reaches t. A NaN t (frustum_children: a plane product overflowed) bounds
  // nothing: all of them.
  auto reaching = [&](float t, std::uint32_t mask) {
    if (t != t) return mask & ~done;
    std::uint32_t m = 0;
    for (int c = 0; c < C; ++c) m |= movemask<L>(vl(t) <= pk.tfar[c]) << (c * L);
    return m & mask & ~done;
  };
  // Ray i's hit changed: shrink its bound (closest hit) or retire it (any hit).
  auto hit_changed = [&](std::uint32_t changed) {
    if (changed == 0) return;
    alignas(64) float tf[P];
    for (int c = 0; c < C; ++c) store<L>(tf + c * L, pk.tfar[c]);
    for (std::uint32_t m = changed; m; m = clear_first(m)) {
      const int i = first_bit(m);
      tf[i] = AnyHit ? -1.0f : hits[i].t;
    }
    for (int c = 0; c < C; ++c) pk.tfar[c] = load<L>(tf + c * L);
    if constexpr (AnyHit) done |= changed;
    refresh_tfar_max();
  };

  PacketOctantRays<P> octant;  // the box test's constants: the frustum says the rays share one octant
  make_packet_octant_rays<W, P>(pk, frustum.near_off, frustum.far_off, octant);

  CoherentEntry stack[stack_capacity<W>];
  int sp = 0;
  std::uint32_t cur = ChildRef::make_inner(0), active = packet;
  for (;;) {
    if (coherent_switch_threshold<AnyHit> > 0 && popcount(active) <= coherent_switch_threshold<AnyHit>) {
      // Few rays left in this subtree: finish it ray by ray.
      std::uint32_t changed = 0;
      for (std::uint32_t m = active; m; m = clear_first(m)) {
        const int i = first_bit(m);
        const NodeRay n = make_node_ray<W>(rays[i]);
        const NodeRayV<W> nv(n);
        LazyWatertightRay<W> wv(tri_of(i));
        const Hit before = hits[i];
        if (!trace1<W, AnyHit, false>(bvh, nv, wv, cur, hits[i])) return false;
        if (hits[i].prim != before.prim || hits[i].t != before.t) changed |= 1u << i;
      }
      hit_changed(changed);
      if (AnyHit && done == packet) return true;
    } else if (ChildRef::is_inner(cur)) {
      const WideNode<W>& node = nodes[ChildRef::node_index(cur)];
      if (sp + W > stack_capacity<W>) return false;
      vfloat<W> entry;
      const std::uint32_t candidates = frustum_children<W>(node, frustum, tfar_max, entry);
      alignas(64) float bound[W];
      store<W>(bound, entry);
      const int first_entry = sp;
      for (std::uint32_t cm = candidates; cm; cm = clear_first(cm)) {
        const int k = first_bit(cm);
        if (ChildRef::is_empty(node.child[k])) continue;
        const std::uint32_t m = intersect_child_octant<W, P>(node, k, pk, octant) & active & ~done;
        if (m != 0) {
          prefetch_coherent_child<W>(nodes, blocks, node.child[k]);
          stack[sp++] = {node.child[k], bound[k], m};
        }
      }
      const int hit_children = sp - first_entry;
      if (hit_children > 0) {
        if (hit_children > 1 && !AnyHit) {
          // Far to near by the bound (insertion sort, n <= W); NaN bounds stay where they are.
          for (int a = first_entry + 1; a < sp; ++a) {
            const CoherentEntry e = stack[a];
            int b = a;
            for (; b > first_entry && stack[b - 1].t < e.t; --b) stack[b] = stack[b - 1];
            stack[b] = e;
          }
        }
        --sp;
        cur = stack[sp].ref;
        active = stack[sp].rays;
        continue;
      }
    } else {
      // Leaf: all its rays against each triangle at once when enough of them reach it, else ray by ray.
      const std::uint32_t first = ChildRef::first_block(cur), count = ChildRef::block_count(cur);
      hit_changed(
          intersect_leaf_rays<W, P, AnyHit>(blocks, first, count, pk, packet, tr, tr_ready, tri_of, active, hits,
                                            &frustum, tfar_max));
      if (AnyHit && done == packet) return true;
    }
    // Pop the next entry that some ray may still need.
    for (;;) {
      if (sp == 0) return true;
      const CoherentEntry& e = stack[--sp];
      const std::uint32_t m = reaching(e.t, e.rays);
      if (m != 0) {
        cur = e.ref;
        active = m;
        break;
      }
    }
  }
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

}  // namespace mq::detail::packet_detail
