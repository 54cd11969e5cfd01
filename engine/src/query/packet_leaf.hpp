#pragma once
// The packet-wide leaf test: one triangle against all active rays of a packet at once, instead of each active ray
// against the leaf's blocks (Embree's hybrid intersectors do the same for their packet leaves). It pays when many
// rays of a coherent packet reach the same leaf, as camera rays do.
//
// Bitwise the single-ray answer. Every lane repeats, operation by operation, what intersect_block
// (watertight_simd.hpp) computes for its ray and this triangle: the same shear (the vertex coordinate is broadcast
// instead of loaded per triangle lane), the same unfused edge functions with the same certainty bound, the same t
// expression; uncertain lanes go to the scalar reference, like there. Hits are merged one by one with the same tie
// rule (smaller t, then smaller prim id), and u, v are the same single divisions. This requires the rays to share
// one axis permutation (kx, ky, kz), which coherent packets do; the others take the per-ray path.
#include <bit>
#include <cfloat>
#include <cstdint>
#include <utility>

#include "bvh/triangle_block.hpp"
#include "math/watertight.hpp"
#include "query/packet_frustum.hpp"
#include "query/ray_single.hpp"
#include "query/watertight_simd.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail::packet_detail {

/// The watertight setups of the packet's rays that share one axis permutation, as SoA vectors.
template <int P>
struct PacketTriangleRays {
  static constexpr int L = std::min(P, simd::max_lanes);
  static constexpr int C = P / L;
  using vf = simd::vfloat<L>;
  vf ox[C], oy[C], oz[C];  ///< origin, permuted
  vf sx[C], sy[C], sz[C];
  vf tmin[C];
  int kx = 0, ky = 1, kz = 2;
  std::uint32_t rays = 0;  ///< the rays set up here: all share (kx, ky, kz)
};

/// A leaf reached by at least this many rays sharing an axis permutation is tested triangle by triangle against
/// all of them at once, the others ray by ray. One triangle costs about what one ray's block of W triangles costs,
/// per vector of rays.
template <int P>
inline constexpr int packet_leaf_min_rays = 6 * PacketTriangleRays<P>::C;

/// Fills `out` with the watertight setups (make_valid_watertight_ray, lane by lane and bitwise) of the rays in
/// `candidates` (not empty) that share the axis permutation of the first one, SIMD over the rays. `pk` is the
/// packet (PacketRays<P>: SoA vectors org, dir, tmin of L lanes, C of them); every candidate must be valid.
template <int P, class Packet>
void make_packet_triangle_rays(const Packet& pk, std::uint32_t candidates, PacketTriangleRays<P>& out) {
  using namespace simd;
  constexpr int L = PacketTriangleRays<P>::L;
  using vf = vfloat<L>;
  // The axis choice of make_valid_watertight_ray per lane: kz = argmax |d| (ties as there), and whether d[kz] < 0
  // (which swaps kx and ky); the permutation is a function of (kz, swap).
  std::uint32_t kz_bits[3] = {0, 0, 0}, neg_bits[3] = {0, 0, 0};
  for (int c = 0; c < PacketTriangleRays<P>::C; ++c) {
    const vf ax = abs<L>(pk.dir[0][c]), ay = abs<L>(pk.dir[1][c]), az = abs<L>(pk.dir[2][c]);
    const std::uint32_t xy = movemask<L>(ax > ay), xz = movemask<L>(ax > az), yz = movemask<L>(ay > az);
    const std::uint32_t z0 = xy & xz, z1 = ~xy & yz, z2 = ~(z0 | z1);
    const std::uint32_t lanes = L == 32 ? ~0u : (1u << L) - 1u;
    kz_bits[0] |= (z0 & lanes) << (c * L), kz_bits[1] |= (z1 & lanes) << (c * L), kz_bits[2] |= (z2 & lanes) << (c * L);
    for (int k = 0; k < 3; ++k) neg_bits[k] |= movemask<L>(pk.dir[k][c] < vf(0.0f)) << (c * L);
  }
  const int ref = first_bit(candidates);
  const int kz = (kz_bits[0] >> ref) & 1u ? 0 : (kz_bits[1] >> ref) & 1u ? 1 : 2;
  const bool swap = (neg_bits[kz] >> ref) & 1u;
  out.kz = kz;
  out.kx = (kz + 1) % 3;
  out.ky = (out.kx + 1) % 3;
  if (swap) std::swap(out.kx, out.ky);
  out.rays = candidates & kz_bits[kz] & (swap ? neg_bits[kz] : ~neg_bits[kz]);
  for (int c = 0; c < PacketTriangleRays<P>::C; ++c) {
    out.ox[c] = pk.org[out.kx][c], out.oy[c] = pk.org[out.ky][c], out.oz[c] = pk.org[out.kz][c];
    out.sx[c] = pk.dir[out.kx][c] / pk.dir[out.kz][c];
    out.sy[c] = pk.dir[out.ky][c] / pk.dir[out.kz][c];
    out.sz[c] = vf(1.0f) / pk.dir[out.kz][c];
    out.tmin[c] = pk.tmin[c];
  }
}

/// Intersects the rays in `rays` (a subset of tr.rays) with the triangles of blocks [first, first + count),
/// merging into hits[i] by the tie rule; tri_of(i) gives ray i's scalar setup (WatertightRay, for the rare
/// uncertain lanes); `tfar[i]` is ray i's current upper t bound (its tmax with no hit yet, else its closest hit's
/// t: the closest-hit merge relies on hits[i].t >= tfar[i]) and shrinks with new closest hits. AnyHit: a ray stops
/// at its first hit (hits[i].prim set). Returns the rays whose hit changed.
///
/// `frustum` (optional: made for a superset of `rays` and usable) with `tfar_max` (>= every tfar[i]) first culls
/// the triangles whose bounding box no ray can enter, W at a time: a ray whose watertight test hits a triangle
/// enters its box (the BVH's own invariant, a leaf box being the same min / max of the vertices), and the frustum
/// keeps every box some ray of it enters (packet_frustum.hpp).
template <int W, int P, bool AnyHit, class TriOf>
std::uint32_t intersect_leaf_packet(const TriangleBlock<W>* blocks, std::uint32_t first, std::uint32_t count,
                                    const PacketTriangleRays<P>& tr, TriOf&& tri_of, std::uint32_t rays,
                                    float* tfar, Hit* hits, const PacketFrustum<W>* frustum = nullptr,
                                    float tfar_max = inf) {
  using namespace simd;
  constexpr int L = PacketTriangleRays<P>::L;
  constexpr int C = PacketTriangleRays<P>::C;
  using vf = vfloat<L>;
  using vw = vfloat<W>;
  const vf zero(0.0f);
  std::uint32_t changed = 0;
  // The bounds in registers: a vector load of lanes just stored one by one would wait on store forwarding.
  vf tfv[C];
  for (int c = 0; c < C; ++c) tfv[c] = load<L>(tfar + c * L);
  // Closest hit: the winners of this leaf so far, per lane (`won`, bit i = ray i): t is tfv, the prim id's bits,
  // and the unnormalized barycentrics with their divisor (u = bu / bd, v = bv / bd, the reference's divisions,
  // done once per leaf; bd = 1 and bu, bv = u, v for a lane the scalar reference decided). Written to hits at the
  // end, so a triangle's hits merge with a few blends and no loop over lanes.
  vf bprim[C], bu[C], bv[C], bd[C];
  for (int c = 0; c < C; ++c) bprim[c] = bu[c] = bv[c] = bd[c] = zero;
  std::uint32_t won = 0;
  for (std::uint32_t b = first; b < first + count && rays; ++b) {
    const TriangleBlock<W>& block = blocks[b];
    const float* v0 = block.v0_x;  // v1 = v0 + 3W, v2 = v0 + 6W; axis a of vertex k at v0 + (3k + a) * W
    std::uint32_t keep = (1u << W) - 1u;
    if (frustum != nullptr) {
      alignas(64) float box[6 * W];  // lo x, y, z, hi x, y, z
      for (int a = 0; a < 3; ++a) {
        const vw p0 = load<W>(v0 + a * W), p1 = load<W>(v0 + (3 + a) * W), p2 = load<W>(v0 + (6 + a) * W);
        store<W>(box + a * W, min<W>(min<W>(p0, p1), p2));
        store<W>(box + (3 + a) * W, max<W>(max<W>(p0, p1), p2));
      }
      vw entry;
      keep = frustum_boxes<W>(box, *frustum, tfar_max, entry);
    }
    for (std::uint32_t jm = keep; jm && rays; jm = clear_first(jm)) {
      const int j = first_bit(jm);
      const std::uint32_t prim = block.prim[j];
      if (prim == invalid_prim) continue;
      auto coord = [&](int vertex, int axis) { return vf(v0[(3 * vertex + axis) * W + j]); };
      const vf vprim(std::bit_cast<float>(prim));  // the id's bits, only moved by blends
      const vf p[3][3] = {{coord(0, tr.kx), coord(0, tr.ky), coord(0, tr.kz)},
                          {coord(1, tr.kx), coord(1, tr.ky), coord(1, tr.kz)},
                          {coord(2, tr.kx), coord(2, tr.ky), coord(2, tr.kz)}};
      for (int c = 0; c < C; ++c) {
        const std::uint32_t lanes = (rays >> (c * L)) & (L == 32 ? ~0u : (1u << L) - 1u);
        if (lanes == 0) continue;
        // Mirrors watertight_detail::shear for each vertex.
        vf x[3], y[3], z[3];
        for (int k = 0; k < 3; ++k) {
          const vf ax = p[k][0] - tr.ox[c];
          const vf ay = p[k][1] - tr.oy[c];
          z[k] = p[k][2] - tr.oz[c];
          x[k] = fmadd<L>(-tr.sx[c], z[k], ax);
          y[k] = fmadd<L>(-tr.sy[c], z[k], ay);
        }
        vmask<L> certain = zero == zero;
        const vf U = watertight_detail::edge<L>(x[2], y[2], x[1], y[1], certain);
        const vf V = watertight_detail::edge<L>(x[0], y[0], x[2], y[2], certain);
        const vf Wt = watertight_detail::edge<L>(x[1], y[1], x[0], y[0], certain);
        const std::uint32_t certain_bits = movemask<L>(certain);
        const std::uint32_t same_sign = lanes & certain_bits & ~watertight_detail::mixed_signs<L>(U, V, Wt);
        std::uint32_t redo = lanes & ~certain_bits;
        // Any hit: most triangles are missed by every ray, so skip the rest. Closest hit: no branch here -- whether
        // some ray hits this triangle is close to a coin toss in a camera tile (a third of the triangles tested), and
        // the blends below cost less than the mispredictions (-3..-6% packet16 camera time).
        if (AnyHit && (same_sign | redo) == 0) continue;
        const vf det = U + V + Wt;
        const vf T = tr.sz[c] * (U * z[0] + V * z[1] + Wt * z[2]);
        const vf t = T / det;
        const vf tf = tfv[c];
        // As intersect_block: lanes whose T or det overflows float go to the reference; a t not finite is no hit.
        const std::uint32_t overflow =
            same_sign & ~movemask<L>((abs<L>(T) < vf(FLT_MAX)) & (abs<L>(det) < vf(FLT_MAX)));
        redo |= overflow;
        std::uint32_t hit = (same_sign & ~overflow) &
                            movemask<L>((det != zero) & (t >= tr.tmin[c]) & (t <= tf) & (abs<L>(t) < vf(inf)));
        // Lanes within rounding of an edge, or whose T or det overflows: decided by the scalar reference (rare).
        alignas(64) float rt[L], ru[L], rv[L];
        std::uint32_t ref_hit = 0;
        if (redo != 0) {
          alignas(64) float tfs[L];
          store<L>(tfs, tf);
          const Vec3 a{block.v0_x[j], block.v0_y[j], block.v0_z[j]};
          const Vec3 bb{block.v1_x[j], block.v1_y[j], block.v1_z[j]};
          const Vec3 cc{block.v2_x[j], block.v2_y[j], block.v2_z[j]};
          for (std::uint32_t r = redo; r; r = clear_first(r)) {
            const int l = first_bit(r);
            TriangleHitT h;
            if (intersect_watertight(tri_of(c * L + l), a, bb, cc, tfs[l], h)) {
              ref_hit |= 1u << l;
              rt[l] = h.t, ru[l] = h.u, rv[l] = h.v;
            }
          }
        }
        if constexpr (AnyHit) {
          for (std::uint32_t m = hit | ref_hit; m; m = clear_first(m)) {
            const int i = c * L + first_bit(m);
            hits[i].prim = prim;
            rays &= ~(1u << i);
            changed |= 1u << i;
          }
        } else {
          // A lane nearer than its bound is nearer than its best hit so far (the bound is that hit's t, or tmax
          // with no hit yet, when the best t is inf): it wins outright.
          const std::uint32_t closer = hit & movemask<L>(t < tf);
          const vmask<L> m = mask_from_bits<L>(closer);
          tfv[c] = select<L>(m, t, tfv[c]);
          bprim[c] = select<L>(m, vprim, bprim[c]);
          bu[c] = select<L>(m, V, bu[c]);
          bv[c] = select<L>(m, Wt, bv[c]);
          bd[c] = select<L>(m, det, bd[c]);
          won |= closer << (c * L);
          // Hits at the bound (ties) and the reference's: the tie rule (smaller t, then smaller prim), ray by ray.
          if (const std::uint32_t rest = (hit & ~closer) | ref_hit; rest != 0) {
            alignas(64) float ct[L], cu[L], cv[L], cd[L], wt[L], wp[L], wu[L], wv[L], wd[L];
            store<L>(ct, t), store<L>(cu, V), store<L>(cv, Wt), store<L>(cd, det);
            store<L>(wt, tfv[c]), store<L>(wp, bprim[c]), store<L>(wu, bu[c]), store<L>(wv, bv[c]);
            store<L>(wd, bd[c]);
            for (std::uint32_t r = rest; r; r = clear_first(r)) {
              const int l = first_bit(r);
              const int i = c * L + l;
              const bool ref = (ref_hit >> l) & 1u;
              const float tl = ref ? rt[l] : ct[l];
              const bool has = (won >> i) & 1u;  // the best so far is this leaf's, else hits[i]
              const float best_t = has ? wt[l] : hits[i].t;
              const std::uint32_t best_prim = has ? std::bit_cast<std::uint32_t>(wp[l]) : hits[i].prim;
              if (tl < best_t || (tl == best_t && prim < best_prim)) {
                wt[l] = tl, wp[l] = std::bit_cast<float>(prim);
                wu[l] = ref ? ru[l] : cu[l], wv[l] = ref ? rv[l] : cv[l], wd[l] = ref ? 1.0f : cd[l];
                won |= 1u << i;
              }
            }
            tfv[c] = load<L>(wt), bprim[c] = load<L>(wp), bu[c] = load<L>(wu), bv[c] = load<L>(wv);
            bd[c] = load<L>(wd);
          }
        }
      }
    }
  }
  for (int c = 0; c < C; ++c) store<L>(tfar + c * L, tfv[c]);
  if constexpr (!AnyHit) {
    for (int c = 0; c < C; ++c) {
      const std::uint32_t lanes = (won >> (c * L)) & (L == 32 ? ~0u : (1u << L) - 1u);
      if (lanes == 0) continue;
      alignas(64) float wt[L], wp[L], wu[L], wv[L];
      store<L>(wt, tfv[c]), store<L>(wp, bprim[c]), store<L>(wu, bu[c] / bd[c]), store<L>(wv, bv[c] / bd[c]);
      for (std::uint32_t r = lanes; r; r = clear_first(r)) {
        const int l = first_bit(r);
        hits[c * L + l] = Hit{wt[l], std::bit_cast<std::uint32_t>(wp[l]), wu[l], wv[l]};
      }
    }
    changed = won;
  }
  return changed;
}

/// The per-ray leaf path: each ray of `rays` against the blocks [first, first + count) with the single-ray block
/// test, merging into hits[i] by the tie rule (bitwise the single-ray kernel's leaf). tri_of(i) gives ray i's
/// WatertightRay. AnyHit: a ray stops at its first hit (hits[i].prim set). Returns the rays whose hit changed.
template <int W, bool AnyHit, class TriOf>
std::uint32_t intersect_leaf_per_ray(const TriangleBlock<W>* blocks, std::uint32_t first, std::uint32_t count,
                                     TriOf&& tri_of, std::uint32_t rays, Hit* hits) {
  std::uint32_t changed = 0;
  for (std::uint32_t m = rays; m; m = simd::clear_first(m)) {
    const int i = simd::first_bit(m);
    const WatertightRay& w = tri_of(i);
    const WatertightRayV<W> wv(w);
    Hit& best = hits[i];
    const Hit before = best;
    for (std::uint32_t b = first; b < first + count; ++b) {
      const BlockHits<W> h = intersect_block<W, AnyHit>(wv, blocks[b], AnyHit ? w.tmax : std::min(w.tmax, best.t));
      if (h.mask == 0) continue;
      if constexpr (AnyHit) {
        best.prim = blocks[b].prim[simd::first_bit(h.mask)];
        break;
      } else {
        single_detail::merge_block_hits<W>(h, blocks[b], best);
      }
    }
    if (best.prim != before.prim || best.t != before.t) changed |= 1u << i;
  }
  return changed;
}

/// The leaf work of both packet traversals: the rays of `active` sharing the permutation of `tr` go through
/// intersect_leaf_packet when at least packet_leaf_min_rays<P> of them reach the leaf, the others through
/// intersect_leaf_per_ray. `tr` is made from `pk` for the rays `packet` on first use (`tr_ready`). pk.tfar holds
/// each ray's current upper bound and is not changed here. Returns the rays whose hit changed: the caller updates
/// their bounds from `hits`.
template <int W, int P, bool AnyHit, class Packet, class TriOf>
std::uint32_t intersect_leaf_rays(const TriangleBlock<W>* blocks, std::uint32_t first, std::uint32_t count,
                                  const Packet& pk, std::uint32_t packet, PacketTriangleRays<P>& tr, bool& tr_ready,
                                  TriOf&& tri_of, std::uint32_t active, Hit* hits,
                                  const PacketFrustum<W>* frustum = nullptr, float tfar_max = inf) {
  constexpr int L = Packet::L;
  std::uint32_t changed = 0, per_ray = active;
  if (simd::popcount(active) >= packet_leaf_min_rays<P>) {
    if (!tr_ready) {
      make_packet_triangle_rays<P>(pk, packet, tr);
      tr_ready = true;
    }
    const std::uint32_t together = active & tr.rays;
    if (simd::popcount(together) >= packet_leaf_min_rays<P>) {
      alignas(64) float tf[P];
      for (int c = 0; c < Packet::C; ++c) simd::store<L>(tf + c * L, pk.tfar[c]);
      changed = intersect_leaf_packet<W, P, AnyHit>(blocks, first, count, tr, tri_of, together, tf, hits, frustum,
                                                    tfar_max);
      per_ray = active & ~together;
    }
  }
  return changed | intersect_leaf_per_ray<W, AnyHit>(blocks, first, count, tri_of, per_ray, hits);
}

}  // namespace mq::detail::packet_detail
