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
#include <algorithm>
#include <cmath>

#include "bvh/bvh_scene.hpp"
#include "math/closest_triangle.hpp"
#include "meshquery/geometry.hpp"
#include "query/closest_traversal.hpp"
#include "simd/point_triangle_distance.hpp"

namespace mq::detail {

namespace {

/// The squared SIMD distances of a block's lanes, and the bit set of its real (non-padding) lanes whose distance
/// is not above bound2 (NaN lanes included: the reference decides them).
template <int W>
std::uint32_t candidate_lanes(const TriangleBlock<W>& blk, Vec3 p, float bound2, float (&d2)[W]) {
  const simd::vfloat<W> d = point_triangle_distance2<W>(blk, p);
  simd::store<W>(d2, d);
  const simd::vint<W> prims = simd::load_int<W>(blk.prim);
  const std::uint32_t padding = simd::movemask<W>(simd::as_fmask<W>(prims == simd::vint<W>(-1)));
  return ~(simd::movemask<W>(d > simd::vfloat<W>(bound2)) | padding) & ((1u << W) - 1u);
}

/// The lane of `bits` (not empty) with the smallest d2 (the first such; the first lane of bits when NaNs hide it).
template <int W>
int nearest_lane(const float (&d2)[W], std::uint32_t bits) {
  using V = simd::vfloat<W>;
  const V masked = simd::select<W>(simd::mask_from_bits<W>(bits), simd::load<W>(d2), V(inf));
  const std::uint32_t at_min = simd::movemask<W>(masked == V(simd::reduce_min<W>(masked))) & bits;
  return simd::first_bit(at_min != 0 ? at_min : bits);
}

template <int W>
Triangle lane_triangle(const TriangleBlock<W>& blk, int i) {
  return {{blk.v0_x[i], blk.v0_y[i], blk.v0_z[i]}, {blk.v1_x[i], blk.v1_y[i], blk.v1_z[i]},
          {blk.v2_x[i], blk.v2_y[i], blk.v2_z[i]}};
}

/// The running answer: the reference result of the best lane so far, with the naive scene's rule.
struct Best {
  TrianglePointD r;  // dist2 = +inf
  std::uint32_t prim = invalid_prim;

  /// Decides lane i of blk with the reference; true when it became the best.
  template <int W>
  bool offer(const TriangleBlock<W>& blk, int i, const DVec3& pd) {
    const Triangle t = lane_triangle(blk, i);
    if (!is_usable(t.v0) || !is_usable(t.v1) || !is_usable(t.v2)) return false;
    const TrianglePointD q = closest_point_on_triangle_d(pd, DVec3(t.v0), DVec3(t.v1), DVec3(t.v2));
    if (q.dist2 < r.dist2 || (q.dist2 == r.dist2 && blk.prim[i] < prim)) {
      r = q;
      prim = blk.prim[i];
      return true;
    }
    return false;
  }

  ClosestPoint result(float max_dist) const { return to_closest_point(r, prim, max_dist); }
};

/// Nearest-first traversal; the reference decides every lane that may beat the current best. Exact as long as the
/// SIMD distance never exceeds the reference by more than `slack` (see closest_slack).
template <int W>
ClosestPoint closest_eager(const BvhArrays<W>& a, Vec3 p, float max_dist, float slack) {
  const DVec3 pd(p);
  Best best;
  float bound = max_dist + slack;
  float bound2 = bound * bound;
  auto decide = [&](const TriangleBlock<W>& blk, int i) {
    if (best.offer(blk, i, pd)) {
      bound = std::min(max_dist, float(std::sqrt(best.r.dist2))) + slack;
      bound2 = bound * bound;
    }
  };
  traverse_nearest<W>(a.nodes, a.blocks, p, bound2, [&](const TriangleBlock<W>& blk) {
    alignas(64) float d2[W];
    std::uint32_t bits = candidate_lanes(blk, p, bound2, d2);
    if (bits == 0) return;
    if (simd::clear_first(bits) != 0) {
      // Several candidates: decide the nearest first, so that the bound it sets spares the reference for the
      // others (armadillo, uniform points: 11.7 -> ~10 reference calls per query).
      const int i = nearest_lane<W>(d2, bits);
      decide(blk, i);
      bits &= ~(1u << i);
    }
    for (; bits != 0; bits = simd::clear_first(bits)) {
      const int i = simd::first_bit(bits);
      if (!(d2[i] > bound2)) decide(blk, i);  // else overtaken by a lane of this block
    }
  });
  return best.result(max_dist);
}

}  // namespace

template <int W>
ClosestPoint BvhScene<W>::closest_point(Vec3 p, float max_dist) const {
  // Nothing to find: no finite triangle, a non-finite point, or a NaN / negative range.
  if (arrays_.nodes.empty() || !is_finite(p) || !(max_dist >= 0.0f)) return ClosestPoint{};
  return closest_eager(arrays_, p, max_dist, closest_slack(arrays_.nodes[0], p));
}

template <int W>
void BvhScene<W>::triangles_within(Vec3 p, float radius, std::vector<std::uint32_t>& out) const {
  const auto& nodes = arrays_.nodes;
  if (nodes.empty() || !is_finite(p) || !(radius >= 0.0f)) return;
  const float bound = radius + closest_slack(nodes[0], p);
  const float bound2 = bound * bound;
  traverse_nearest<W>(nodes, arrays_.blocks, p, bound2, [&](const TriangleBlock<W>& blk) {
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
template void BvhScene<4>::triangles_within(Vec3, float, std::vector<std::uint32_t>&) const;
template void BvhScene<8>::triangles_within(Vec3, float, std::vector<std::uint32_t>&) const;

}  // namespace mq::detail
