#pragma once
// Packet kernels: P = 8 or 16 coherent rays (camera rays in tiles) traverse the W-wide BVH together, so one node
// fetch serves the whole packet (Wald, Slusallek et al. 2001; Embree kernels/bvh/bvh_intersector_hybrid.h).
//
// - The packet is structure-of-arrays over rays, L = min(P, simd::max_lanes) rays per vector and C = P / L
//   vectors (16 rays are 1 x 16 lanes with AVX-512, else 2 x 8). An active mask (bit i = ray i) says which rays
//   take part in the current subtree.
// - For each non-empty child the box test runs for all active rays (the per-ray octant is handled by min/max of
//   the two slab planes; the same conservative widening as ray_node_test.hpp). Children hit by some ray are
//   pushed far to near by their smallest entry distance, each with its per-ray entry distances and mask, so rays
//   whose current hit is closer drop out when the entry is popped.
// - When few rays remain active in a subtree (at most `packet_switch_threshold<P>`: Embree switches at about 7
//   of 8 and 14 of 16), each of them finishes that subtree with the single-ray kernel. Leaves are intersected per
//   active ray with the single-ray block test, so every hit is bitwise the single-ray one.
// - Packets whose rays share an octant and an axis permutation (camera tiles) take the coherent traversal
//   (packet_coherent.hpp): frustum-ordered, scalar stack entries, packet-wide leaves. The rest of this file is the
//   general packet traversal for the others.
// - Frustum culling (packet_frustum.hpp): when the packet's rays share an octant, one W-wide conservative test per
//   node skips the children no ray can enter before the per-ray tests run.
// - Leaves reached by many rays sharing an axis permutation are tested triangle by triangle against all of them
//   at once (packet_leaf.hpp), bitwise like the per-ray block test used for the others.
// - Rays the fast box form cannot represent (NodeRay::robust) and invalid rays never join a packet.
// - Setup is SIMD over the rays; a ray's watertight setup is made when it first reaches a leaf. Rays missing the
//   union of the root's child boxes are answered right after setup (most packets of a camera miss the mesh).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>

#include "bvh/bvh_scene.hpp"
#include "query/packet_coherent.hpp"
#include "query/packet_frustum.hpp"
#include "query/packet_leaf.hpp"
#include "query/packet_rays.hpp"
#include "query/ray_node_test.hpp"
#include "query/ray_single.hpp"
#include "query/watertight_simd.hpp"

namespace mq::detail {

/// A subtree with at most this many active rays of a P-ray packet is finished ray by ray (single-ray kernel).
/// Measured on armadillo camera tiles (BVH8, one thread, vs rtcIntersect16 in the same process): thresholds 2, 6,
/// 10 and 13 of 16 gave 0.54x, 0.51x, 0.49x, 0.46x -- our leaves are per ray, so Embree's 14 does not carry over.
template <int P>
inline constexpr int packet_switch_threshold = P == 16 ? 6 : 3;

/// True when a batch looks coherent enough for packets: sampled groups of 16 consecutive rays mostly share an
/// origin and point within a few degrees of each other (camera rays in row-major order do). Cheap: at most 64
/// groups are inspected.
bool batch_looks_coherent(std::span<const Ray> rays);

namespace packet_detail {

/// How far ahead of the packet being traced a batch prefetches rays: 64 rays, 4 packets of 16 (2 KiB). A camera's
/// rays stream from memory (1024^2 rays are 32 MiB) and most packets miss the mesh, so the next packets' loads
/// otherwise stall their setup. Armadillo camera, BVH8 packet16, one thread, A/B in one process (min of 25):
/// 16.13 / 15.81 / 16.50 ms -> 15.62 / 15.62 / 15.98 ms at 4 packets ahead (2 and 8 about the same).
inline constexpr std::size_t prefetch_rays_ahead = 64;

/// Prefetches rays[first, first + count) into the cache, those that exist.
inline void prefetch_rays(std::span<const Ray> rays, std::size_t first, std::size_t count) {
  if (first >= rays.size()) return;
  const char* p = reinterpret_cast<const char*>(rays.data() + first);
  const std::size_t bytes = std::min(count, rays.size() - first) * sizeof(Ray);
  for (std::size_t b = 0; b < bytes; b += 64) __builtin_prefetch(p + b);
}

/// A packet stack entry: per-ray entry distances (valid where `mask` is set). 64-byte aligned rows.
template <int P>
struct alignas(64) PacketEntry {
  float t[P];
  std::uint32_t ref;
  std::uint32_t mask;
};

/// Packet stack capacity: 64 levels of (W - 1) pushes. Deeper trees make the packet fall back to single rays.
template <int W>
inline constexpr int packet_stack_capacity = 64 * (W - 1) + W;

/// The smallest entry distance among the rays in `mask` (not empty).
template <int P>
inline float min_entry(const float* t, std::uint32_t mask) {
  float m = t[simd::first_bit(mask)];
  for (mask = simd::clear_first(mask); mask; mask = simd::clear_first(mask)) m = std::min(m, t[simd::first_bit(mask)]);
  return m;
}

/// The rays of `mask` whose current closest hit may lie at or beyond their entry distance into `e`.
template <int P>
inline std::uint32_t still_open(const PacketEntry<P>& e, const PacketRays<P>& pk) {
  constexpr int L = PacketRays<P>::L;
  std::uint32_t m = 0;
  for (int c = 0; c < PacketRays<P>::C; ++c) m |= simd::movemask<L>(simd::load<L>(e.t + c * L) <= pk.tfar[c]) << (c * L);
  return m & e.mask;
}

/// Sets lane i of the packet's tfar vectors.
template <int P>
inline void set_tfar(PacketRays<P>& pk, int i, float t) {
  constexpr int L = PacketRays<P>::L;
  alignas(64) float row[L];
  simd::store<L>(row, pk.tfar[i / L]);
  row[i % L] = t;
  pk.tfar[i / L] = simd::load<L>(row);
}

}  // namespace packet_detail

/// Traces rays[0, n) (n <= P) as one packet; hits[i] (P entries) receives ray i's closest hit; AnyHit: hits[i]
/// is a hit (prim set, t meaningless) when ray i is occluded. `root` caches root_box of the root node across the
/// packets one thread traces. Returns false when a stack would overflow (the caller then answers the rays one by
/// one).
template <int W, int P, bool AnyHit>
bool trace_packet(const BvhArrays<W>& bvh, packet_detail::LazyRootBox& root, std::span<const Ray> rays, Hit* hits) {
  using namespace simd;
  using namespace packet_detail;
  PacketRays<P> pk;
  std::uint32_t valid = 0, packet = 0;
  setup<P>(rays, pk, valid, packet);
  for (int i = 0; i < P; ++i) hits[i] = Hit{};
  if (bvh.nodes.empty() || valid == 0) return true;

  // Rays that cannot join the packet go alone.
  for (std::uint32_t m = valid & ~packet; m; m = clear_first(m)) {
    const int i = first_bit(m);
    const NodeRay n = make_node_ray<W>(rays[i]);
    const NodeRayV<W> nv(n);
    LazyWatertightRay<W> wv(rays[i]);
    const bool ok = n.robust ? trace1<W, AnyHit, true>(bvh, nv, wv, ChildRef::make_inner(0), hits[i])
                             : trace1<W, AnyHit, false>(bvh, nv, wv, ChildRef::make_inner(0), hits[i]);
    if (!ok) return false;
  }
  if (packet == 0) return true;
  // Most packets of a camera miss the mesh (armadillo: 2 of 3 packets of 16 rays, sphere20k: 44%): one test
  // against the union of the root's child boxes answers them before the frustum is built.
  if (!root.ready) {
    root.box = root_box<W>(bvh.nodes[0]);
    root.ready = true;
  }
  packet &= rays_reaching_root<P>(root.box, pk);
  if (packet == 0) return true;

  // The packet's frustum (packet_frustum.hpp). One octant: the coherent traversal (packet_coherent.hpp).
  PacketFrustum<W> frustum;
  make_packet_frustum<W>(pk, packet, frustum);
  if (frustum.usable) return trace_coherent<W, P, AnyHit>(bvh, rays, pk, packet, frustum, hits);
  // Per-ray watertight setups, made when the ray first reaches a leaf.
  WatertightRay tri[P];
  std::uint32_t tri_ready = 0;
  // The packet-wide leaf test's setup, made when a leaf is first reached by enough rays.
  PacketTriangleRays<P> together_rays;
  bool together_ready = false;
  auto tri_of = [&](int i) -> const WatertightRay& {
    if (!((tri_ready >> i) & 1u)) {
      tri[i] = make_watertight_ray(rays[i]);
      tri_ready |= 1u << i;
    }
    return tri[i];
  };
  // A ray's hit changed: shrink its interval (closest hit) or retire it (any hit).
  std::uint32_t done = 0;
  bool tfar_changed = false;  // some ray's upper bound shrank since tfar_max was computed
  auto hit_changed = [&](int i) {
    tfar_changed = true;
    if constexpr (AnyHit) {
      done |= 1u << i;
      set_tfar<P>(pk, i, -1.0f);
    } else {
      set_tfar<P>(pk, i, hits[i].t);
    }
  };

  // The largest current upper t bound of the packet's rays (bounds the frustum test).
  constexpr int L = PacketRays<P>::L;
  float tfar_max = -inf;
  auto refresh_tfar_max = [&] {
    alignas(64) float t1[P];
    for (int c = 0; c < PacketRays<P>::C; ++c) store<L>(t1 + c * L, pk.tfar[c]);
    tfar_max = -inf;
    for (std::uint32_t m = packet; m; m = clear_first(m)) tfar_max = std::max(tfar_max, t1[first_bit(m)]);
  };
  refresh_tfar_max();

  const WideNode<W>* nodes = bvh.nodes.data();
  const TriangleBlock<W>* blocks = bvh.blocks.data();
  PacketEntry<P> stack[packet_stack_capacity<W>];
  int sp = 0;
  std::uint32_t cur = ChildRef::make_inner(0), active = packet;
  for (;;) {
    if (popcount(active) <= packet_switch_threshold<P>) {
      // Few rays left in this subtree: finish it ray by ray.
      for (std::uint32_t m = active; m; m = clear_first(m)) {
        const int i = first_bit(m);
        const NodeRay n = make_node_ray<W>(rays[i]);
        const NodeRayV<W> nv(n);
        LazyWatertightRay<W> wv(tri_of(i));
        const Hit before = hits[i];
        if (!trace1<W, AnyHit, false>(bvh, nv, wv, cur, hits[i])) return false;
        if (hits[i].prim != before.prim || hits[i].t != before.t) hit_changed(i);
      }
    } else if (ChildRef::is_inner(cur)) {
      const WideNode<W>& node = nodes[ChildRef::node_index(cur)];
      if (sp + W > packet_stack_capacity<W>) return false;
      const int first_entry = sp;
      if (tfar_changed) {
        refresh_tfar_max();
        tfar_changed = false;
      }
      const std::uint32_t candidates = frustum.usable ? frustum_children<W>(node, frustum, tfar_max) : (1u << W) - 1u;
      for (std::uint32_t cm = candidates; cm; cm = clear_first(cm)) {
        const int k = first_bit(cm);
        if (ChildRef::is_empty(node.child[k])) continue;
        PacketEntry<P>& e = stack[sp];
        const std::uint32_t m = intersect_child<W, P>(node, k, pk, e.t) & active;
        if (m == 0) continue;
        e.ref = node.child[k];
        e.mask = m;
        ++sp;
      }
      const int hit_children = sp - first_entry;
      if (hit_children > 1 && !AnyHit) {
        // Far to near by the smallest entry distance (insertion sort, n <= W).
        float key[8];
        for (int j = 0; j < hit_children; ++j) key[j] = min_entry<P>(stack[first_entry + j].t, stack[first_entry + j].mask);
        for (int a = 1; a < hit_children; ++a) {
          const PacketEntry<P> e = stack[first_entry + a];
          const float ka = key[a];
          int b = a;
          for (; b > 0 && key[b - 1] < ka; --b) {
            stack[first_entry + b] = stack[first_entry + b - 1];
            key[b] = key[b - 1];
          }
          stack[first_entry + b] = e;
          key[b] = ka;
        }
      }
      if (hit_children > 0) {
        --sp;
        cur = stack[sp].ref;
        active = stack[sp].mask;
        continue;
      }
    } else {
      // Leaf: per active ray, the single-ray block test (bitwise the single-ray answer).
      const std::uint32_t first = ChildRef::first_block(cur), count = ChildRef::block_count(cur);
      const std::uint32_t changed = intersect_leaf_rays<W, P, AnyHit>(blocks, first, count, pk, packet, together_rays,
                                                                     together_ready, tri_of, active, hits);
      for (std::uint32_t m = changed; m; m = clear_first(m)) hit_changed(first_bit(m));
    }
    // Pop the next entry that still has rays whose current hit may lie beyond its entry distance.
    for (;;) {
      if (sp == 0) return true;
      const PacketEntry<P>& e = stack[--sp];
      const std::uint32_t m = AnyHit ? e.mask & ~done : still_open<P>(e, pk);
      if (m != 0) {
        cur = e.ref;
        active = m;
        break;
      }
    }
  }
}

/// trace_packet making the root's box itself.
template <int W, int P, bool AnyHit>
bool trace_packet(const BvhArrays<W>& bvh, std::span<const Ray> rays, Hit* hits) {
  packet_detail::LazyRootBox root;
  return trace_packet<W, P, AnyHit>(bvh, root, rays, hits);
}

}  // namespace mq::detail
