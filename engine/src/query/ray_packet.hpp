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
// - Rays the fast box form cannot represent (NodeRay::robust) and invalid rays never join a packet.
#include <algorithm>
#include <cstdint>
#include <span>

#include "bvh/bvh_scene.hpp"
#include "query/ray_node_test.hpp"
#include "query/ray_single.hpp"
#include "query/watertight_simd.hpp"

namespace mq::detail {

/// A subtree with at most this many active rays of a P-ray packet is finished ray by ray (single-ray kernel).
template <int P>
inline constexpr int packet_switch_threshold = P == 16 ? 6 : 3;

/// True when a batch looks coherent enough for packets: sampled groups of 16 consecutive rays mostly share an
/// origin and point within a few degrees of each other (camera rays in row-major order do). Cheap: at most 64
/// groups are inspected.
bool batch_looks_coherent(std::span<const Ray> rays);

namespace packet_detail {

/// The rays of one packet, SoA. Lanes beyond the packet or not active hold harmless finite values.
template <int P>
struct PacketRays {
  static constexpr int L = std::min(P, simd::max_lanes);
  static constexpr int C = P / L;
  using vf = simd::vfloat<L>;
  vf rdir[3][C], c_lo[3][C], c_hi[3][C];
  vf tmin[C], tfar[C];          ///< tfar: the ray's tmax, shrunk to its closest hit so far
  NodeRay node[P];
  WatertightRay tri[P];
};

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

/// Fills `pk` for rays[0, n) and returns the mask of rays that can join the packet (valid and not robust-only).
/// `valid` receives the mask of rays that can hit at all.
template <int W, int P>
std::uint32_t setup(std::span<const Ray> rays, PacketRays<P>& pk, std::uint32_t& valid) {
  constexpr int L = PacketRays<P>::L;
  alignas(64) float rdir[3][P], clo[3][P], chi[3][P], tmin[P], tfar[P];
  std::uint32_t packet = 0;
  valid = 0;
  for (int i = 0; i < P; ++i) {
    bool ok = false;
    if (i < static_cast<int>(rays.size())) {
      pk.tri[i] = make_watertight_ray(rays[i]);
      ok = pk.tri[i].valid;
    }
    if (ok) {
      pk.node[i] = make_node_ray<W>(rays[i]);
      valid |= 1u << i;
      if (!pk.node[i].robust) packet |= 1u << i;
    }
    const NodeRay& n = pk.node[i];
    const bool use = (packet >> i) & 1u;
    for (int k = 0; k < 3; ++k) {
      // lo is the near plane of a non-negative direction: pad it towards smaller t, hi towards larger t.
      const bool neg = use && n.near_off[k] != k * W;
      rdir[k][i] = use ? n.rdir[k] : 1.0f;
      clo[k][i] = use ? (neg ? n.c_far[k] : n.c_near[k]) : 0.0f;
      chi[k][i] = use ? (neg ? n.c_near[k] : n.c_far[k]) : 0.0f;
    }
    tmin[i] = use ? n.tmin : 0.0f;
    tfar[i] = use ? n.tmax : -1.0f;
  }
  for (int c = 0; c < PacketRays<P>::C; ++c) {
    for (int k = 0; k < 3; ++k) {
      pk.rdir[k][c] = simd::load<L>(rdir[k] + c * L);
      pk.c_lo[k][c] = simd::load<L>(clo[k] + c * L);
      pk.c_hi[k][c] = simd::load<L>(chi[k] + c * L);
    }
    pk.tmin[c] = simd::load<L>(tmin + c * L);
    pk.tfar[c] = simd::load<L>(tfar + c * L);
  }
  return packet;
}

/// Box test of child `k` of `node` for all rays of the packet; returns the bit set of rays hitting it (before
/// masking by the active set) and their widened entry distances in `tnear`.
template <int W, int P>
inline std::uint32_t intersect_child(const WideNode<W>& node, int k, const PacketRays<P>& pk, float* tnear) {
  using namespace simd;
  constexpr int L = PacketRays<P>::L;
  using vf = vfloat<L>;
  const vf lo[3] = {vf(node.lo_x[k]), vf(node.lo_y[k]), vf(node.lo_z[k])};
  const vf hi[3] = {vf(node.hi_x[k]), vf(node.hi_y[k]), vf(node.hi_z[k])};
  const vf eps(node_widen);
  std::uint32_t mask = 0;
  for (int c = 0; c < PacketRays<P>::C; ++c) {
    vf t0 = pk.tmin[c], t1 = pk.tfar[c];
    for (int a = 0; a < 3; ++a) {
      const vf ta = fmsub<L>(lo[a], pk.rdir[a][c], pk.c_lo[a][c]);
      const vf tb = fmsub<L>(hi[a], pk.rdir[a][c], pk.c_hi[a][c]);
      t0 = max<L>(t0, min<L>(ta, tb));
      t1 = min<L>(t1, max<L>(ta, tb));
    }
    t0 = fmadd<L>(-abs<L>(t0), eps, t0);
    t1 = fmadd<L>(abs<L>(t1), eps, t1);
    store<L>(tnear + c * L, t0);
    mask |= movemask<L>(t0 <= t1) << (c * L);
  }
  return mask;
}

/// The smallest entry distance among the rays in `mask`.
template <int P>
inline float min_entry(const float* t, std::uint32_t mask) {
  float m = t[simd::first_bit(mask)];
  for (mask = simd::clear_first(mask); mask; mask = simd::clear_first(mask)) m = std::min(m, t[simd::first_bit(mask)]);
  return m;
}

/// One ray finishes subtree `ref` with the single-ray kernel. Returns false on stack overflow.
template <int W, bool AnyHit>
inline bool finish_single(const BvhArrays<W>& bvh, const NodeRay& n, const WatertightRay& w, std::uint32_t ref,
                          Hit& hit) {
  const NodeRayV<W> nv(n);
  LazyWatertightRay<W> wv(w);
  return trace1<W, AnyHit, false>(bvh, nv, wv, ref, hit);
}

}  // namespace packet_detail

/// Traces rays[0, n) (n <= P) as one packet; hits[i] (P entries) receives ray i's closest hit; AnyHit: hits[i]
/// is a hit (prim set, t meaningless) when ray i is occluded. Returns false when a stack would overflow (the
/// caller then answers the rays one by one).
template <int W, int P, bool AnyHit>
bool trace_packet(const BvhArrays<W>& bvh, std::span<const Ray> rays, Hit* hits) {
  using namespace simd;
  using namespace packet_detail;
  constexpr int L = PacketRays<P>::L;
  PacketRays<P> pk;
  std::uint32_t valid = 0;
  std::uint32_t packet = setup<W, P>(rays, pk, valid);
  for (int i = 0; i < P; ++i) hits[i] = Hit{};
  if (bvh.nodes.empty() || valid == 0) return true;
  alignas(64) float tfar[P];
  for (int c = 0; c < PacketRays<P>::C; ++c) store<L>(tfar + c * L, pk.tfar[c]);

  // Rays that cannot join the packet go alone.
  for (std::uint32_t m = valid & ~packet; m; m = clear_first(m)) {
    const int i = first_bit(m);
    const NodeRayV<W> nv(pk.node[i]);
    LazyWatertightRay<W> wv(pk.tri[i]);
    const bool ok = pk.node[i].robust ? trace1<W, AnyHit, true>(bvh, nv, wv, ChildRef::make_inner(0), hits[i])
                                      : trace1<W, AnyHit, false>(bvh, nv, wv, ChildRef::make_inner(0), hits[i]);
    if (!ok) return false;
  }

  const WideNode<W>* nodes = bvh.nodes.data();
  const TriangleBlock<W>* blocks = bvh.blocks.data();
  PacketEntry<P> stack[packet_stack_capacity<W>];
  int sp = 0;
  std::uint32_t cur = ChildRef::make_inner(0), active = packet;
  auto update_tfar = [&](int i) {
    tfar[i] = hits[i].t;
    const int c = i / L, lane_i = i % L;
    alignas(64) float row[L];
    store<L>(row, pk.tfar[c]);
    row[lane_i] = AnyHit ? -1.0f : hits[i].t;  // any hit: a finished ray never enters another box
    pk.tfar[c] = load<L>(row);
  };

  for (;;) {
    if (active != 0 && popcount(active) <= packet_switch_threshold<P>) {
      for (std::uint32_t m = active; m; m = clear_first(m)) {
        const int i = first_bit(m);
        if (!finish_single<W, AnyHit>(bvh, pk.node[i], pk.tri[i], cur, hits[i])) return false;
        if (AnyHit ? hits[i].is_hit() : hits[i].t < tfar[i]) update_tfar(i);
      }
    } else if (active != 0 && ChildRef::is_inner(cur)) {
      const WideNode<W>& node = nodes[ChildRef::node_index(cur)];
      int first_entry = sp, hit_children = 0;
      if (sp + W > packet_stack_capacity<W>) return false;
      for (int k = 0; k < W; ++k) {
        if (ChildRef::is_empty(node.child[k])) continue;
        PacketEntry<P>& e = stack[sp];
        const std::uint32_t m = intersect_child<W, P>(node, k, pk, e.t) & active;
        if (m == 0) continue;
        e.ref = node.child[k];
        e.mask = m;
        ++sp;
        ++hit_children;
      }
      if (hit_children > 1 && !AnyHit) {
        // Far to near by the smallest entry distance (insertion sort on keys, then permute: n <= W).
        float key[8];
        int order[8];
        for (int j = 0; j < hit_children; ++j) {
          key[j] = min_entry<P>(stack[first_entry + j].t, stack[first_entry + j].mask);
          order[j] = j;
        }
        for (int a = 1; a < hit_children; ++a)
          for (int b = a; b > 0 && key[order[b - 1]] < key[order[b]]; --b) std::swap(order[b - 1], order[b]);
        PacketEntry<P> tmp[8];
        for (int j = 0; j < hit_children; ++j) tmp[j] = stack[first_entry + order[j]];
        for (int j = 0; j < hit_children; ++j) stack[first_entry + j] = tmp[j];
      }
      if (hit_children > 0) {
        --sp;
        cur = stack[sp].ref;
        active = stack[sp].mask;
        continue;
      }
    } else if (active != 0) {
      // Leaf: per active ray, the single-ray block test (bitwise the single-ray answer).
      const std::uint32_t first = ChildRef::first_block(cur), count = ChildRef::block_count(cur);
      for (std::uint32_t m = active; m; m = clear_first(m)) {
        const int i = first_bit(m);
        const WatertightRayV<W> wv(pk.tri[i]);
        Hit& best = hits[i];
        for (std::uint32_t b = first; b < first + count; ++b) {
          const BlockHits<W> h = intersect_block<W, AnyHit>(wv, blocks[b], tfar[i]);
          if (h.mask == 0) continue;
          if constexpr (AnyHit) {
            best.prim = blocks[b].prim[first_bit(h.mask)];
            break;
          } else {
            single_detail::merge_block_hits<W>(h, blocks[b], best);
          }
        }
        if (AnyHit ? best.is_hit() : best.t < tfar[i]) update_tfar(i);
      }
    }
    // Pop the next entry that still has rays whose current hit may lie beyond its entry distance.
    for (;;) {
      if (sp == 0) return true;
      const PacketEntry<P>& e = stack[--sp];
      std::uint32_t m = 0;
      for (std::uint32_t b = e.mask; b; b = clear_first(b)) {
        const int i = first_bit(b);
        if (AnyHit ? !hits[i].is_hit() : e.t[i] <= tfar[i]) m |= 1u << i;
      }
      if (m != 0) {
        cur = e.ref;
        active = m;
        break;
      }
    }
  }
}

}  // namespace mq::detail
