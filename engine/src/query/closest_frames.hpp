#pragma once
// Oriented bounds of every child slot of a wide BVH, for closest-point traversal: the triangles under a slot, boxed
// in their own frame (axis 0 = their area-weighted mean normal, axes 1 and 2 = the principal directions of their
// vertices in the plane across it). A point's distance to that oriented box is a lower bound of its distance to the
// slot's triangles, like the distance to the axis-aligned box, and the traversal culls on the larger of the two.
// Why: a query's final ball touches the surface, and the axis-aligned boxes of the surface around the touching
// point reach into the ball (a tilted patch's box sticks out of the patch towards the point), so every query visited
// ~14 nodes and ~19 leaf blocks even with the answer known (armadillo, 52K triangles); boxes in the surface's frame
// are thin along the normal and keep those neighbours out (bvh8, closest_points over the bench's 8192 uniform points,
// one thread: callgrind instructions -14% on armadillo, -31% on sphere20k; CPU time, min of 15 over 3 processes
// interleaved, -9% and -24%). Tried first in a harness: a normal slab alone (one axis) culled almost nothing, the flat
// neighbours of the closest point lie in the same plane; oriented boxes per leaf block, or only for leaf slots, gave
// 5-12%: the frames of inner slots cut the inner nodes visited too (sphere20k 15.7 -> 9.0 per query).
// The frames are a function of the tree's nodes and blocks only (the builder's output or a loaded file), computed
// per slot in double with a fixed order, so they are the same for any thread count.
#include <cstdint>
#include <span>
#include <vector>

#include "bvh/triangle_block.hpp"
#include "bvh/wide_node.hpp"
#include "meshquery/types.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {

/// The oriented boxes of the W child slots of one node, structure of arrays: slot i's box is the set of x with
/// lo[k][i] <= axis_k(i) . x <= hi[k][i] for k = 0, 1, 2, where axis_k(i) = (ax[k][0][i], ax[k][1][i], ax[k][2][i]),
/// three float unit vectors orthogonal to float precision; and a second box, the first turned by 45 degrees about
/// axis 0: the same for k = 3, 4 with axis_3 = (axis_1 + axis_2) r and axis_4 = (axis_2 - axis_1) r, r =
/// float(1/sqrt(2)) (their projections are formed from axis 1's and 2's, see point_frames_distance2), so the slot is
/// bounded by an octagonal prism. Conservative: every corner of every triangle under the slot satisfies it in exact
/// arithmetic (bounds rounded outward). Empty slots: zero axes and lo = -inf, hi = +inf (never constrain; the node
/// test culls them by their child reference).
/// W = 8: 608 bytes (19 x 8 floats); W = 4: 304 bytes.
template <int W>
struct alignas(W * 4) ChildFrames {
  float ax[3][3][W];  ///< [axis k][component x, y, z][slot]
  float lo[5][W];     ///< [axis k][slot]
  float hi[5][W];
};

static_assert(sizeof(ChildFrames<8>) == 608);
static_assert(sizeof(ChildFrames<4>) == 304);

/// r of the turned axes 3 and 4 (see ChildFrames).
inline constexpr float frame_turn = 0.70710678118654752f;

/// The frames of every node, frames[n] for nodes[n].
template <int W>
struct ClosestFrames {
  std::vector<ChildFrames<W>> frames;
};

/// Computes the frames of every slot of the tree (parallel over nodes, deterministic). Precondition: a valid tree
/// (built, or loaded and validated): child references in range, no cycles. O(triangles x depth). Throws
/// std::bad_alloc when memory runs out.
template <int W>
ClosestFrames<W> compute_closest_frames(std::span<const WideNode<W>> nodes, std::span<const TriangleBlock<W>> blocks);

/// Lane i: squared distance from p to slot i's octagonal prism (the larger of its two oriented boxes' distances), a
/// lower bound of the squared distance from p to every triangle under the slot, up to float rounding: below 8 ulp of
/// max(|p|, the tree's coordinates) in distance (the turned axes' projections err by up to 6.2 ulp; the traversal's
/// slack covers it). 0 for empty slots; NaN never arises for finite p with finite bounds, and an
/// infinite term (|p| near FLT_MAX) only makes the bound +inf where the true distance overflows float too.
template <int W>
inline simd::vfloat<W> point_frames_distance2(const ChildFrames<W>& f, Vec3 p) {
  using V = simd::vfloat<W>;
  using simd::load;
  const V px(p.x), py(p.y), pz(p.z), zero(0.0f);
  V t[5];
  for (int k = 0; k < 3; ++k) t[k] = load<W>(f.ax[k][0]) * px + load<W>(f.ax[k][1]) * py + load<W>(f.ax[k][2]) * pz;
  t[3] = (t[1] + t[2]) * V(frame_turn);
  t[4] = (t[2] - t[1]) * V(frame_turn);
  // max(.., 0) last: a NaN gap (inf - inf) becomes 0 (no constraint) under the SSE/AVX max convention.
  auto gap2 = [&](int k) {
    const V gap = simd::max<W>(simd::max<W>(load<W>(f.lo[k]) - t[k], t[k] - load<W>(f.hi[k])), zero);
    return gap * gap;
  };
  // The farther of the two boxes (both hold the slot's triangles, so both distances are lower bounds).
  return gap2(0) + simd::max<W>(gap2(1) + gap2(2), gap2(3) + gap2(4));
}

}  // namespace mq::detail
