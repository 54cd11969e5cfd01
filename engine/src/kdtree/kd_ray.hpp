#pragma once
// The KD-tree's ray traversal kernel (scalar): per-ray setup and the front-to-back t-interval stack walk, with the
// leaf work passed in as a callable.
#include <cmath>
#include <algorithm>
#include <cstdint>
#include <limits>

#include "kdtree/kdtree_scene.hpp"
#include "math/watertight.hpp"

namespace mq::detail {

/// Per-ray data for the traversal: the watertight test's setup, the reciprocal direction, and the rounding slack.
struct KdRay {
  Ray ray;
  WatertightRay w;  ///< the watertight test's per-ray constants; w.valid is false for rays that never hit
  float inv_d[3];
  float t_slack = 0.0f;  ///< bound on the error of any triangle's computed hit t (set by kd_traverse)

  explicit KdRay(const Ray& r) : ray(r), w(make_watertight_ray(r)) {
    for (int k = 0; k < 3; ++k) inv_d[k] = 1.0f / r.direction[k];
  }

  /// The slack that widens a crossing at parameter t of the plane `s` on `axis`: a generous bound on the rounding
  /// error of (s - o) * inv_d, plus t_slack for the error of the hit t of a triangle near that plane.
  float slack(int axis, float s, float t) const {
    constexpr float k = 64.0f * std::numeric_limits<float>::epsilon();
    return k * ((std::fabs(ray.origin[axis]) + std::fabs(s)) * std::fabs(inv_d[axis]) + std::fabs(t)) + t_slack;
  }
};

/// Walks the leaves of the tree that the ray may touch, front to back. leaf(first, count, t_best) tests the
/// triangles prim_indices[first, first + count), sets t_best to the closest accepted hit so far (or leaves it) and
/// returns true to stop the walk (any-hit). Entries starting beyond t_best are skipped.
template <class Leaf>
void kd_traverse(const KdTreeArrays& a, KdRay& kr, Leaf&& leaf) {
  if (a.nodes.empty() || !kr.w.valid) return;
  const Ray& ray = kr.ray;
  // A triangle's hit t is accurate to a few ulp of max |vertex - origin| / max |direction| (see watertight.hpp);
  // bound that by the root box corners.
  float reach = 0.0f, dmax = 0.0f;
  for (int axis = 0; axis < 3; ++axis) {
    reach = std::max({reach, std::fabs(a.bounds.lo[axis] - ray.origin[axis]),
                      std::fabs(a.bounds.hi[axis] - ray.origin[axis])});
    dmax = std::max(dmax, std::fabs(ray.direction[axis]));
  }
  kr.t_slack = 64.0f * std::numeric_limits<float>::epsilon() * 2.0f * (reach / dmax);
  // Clip the ray to the root box, widened by the slack.
  float tnear = ray.tmin, tfar = ray.tmax;
  for (int axis = 0; axis < 3; ++axis) {
    const float o = ray.origin[axis], lo = a.bounds.lo[axis], hi = a.bounds.hi[axis];
    if (ray.direction[axis] == 0.0f || !std::isfinite(kr.inv_d[axis])) {
      if (ray.direction[axis] == 0.0f && (o < lo || o > hi)) return;
      continue;
    }
    float t0 = (lo - o) * kr.inv_d[axis], t1 = (hi - o) * kr.inv_d[axis];
    if (t0 > t1) std::swap(t0, t1);
    t0 -= kr.slack(axis, std::fabs(lo) > std::fabs(hi) ? lo : hi, t0);
    t1 += kr.slack(axis, std::fabs(lo) > std::fabs(hi) ? lo : hi, t1);
    if (!(std::isfinite(t0) && std::isfinite(t1))) continue;  // overflow (absurd magnitudes): do not clip
    tnear = std::max(tnear, t0);
    tfar = std::min(tfar, t1);
  }
  if (!(tnear <= tfar)) return;

  struct Entry {
    std::uint32_t node;
    float tnear, tfar;
  };
  Entry stack[kd_stack_size];
  int top = 0;
  float t_best = inf;
  std::uint32_t node = 0;
  for (;;) {
    if (tnear <= t_best) {
      const KdNode n = a.nodes[node];
      if (!n.is_leaf()) {
        const int axis = n.axis();
        const float s = n.split(), o = ray.origin[axis], d = ray.direction[axis];
        const std::uint32_t below = node + 1, above = n.above_child();
        float tplane = 0.0f, slack = 0.0f;
        const bool crossing = d != 0.0f && std::isfinite(kr.inv_d[axis]) &&
                              std::isfinite(tplane = (s - o) * kr.inv_d[axis]) &&
                              std::isfinite(slack = kr.slack(axis, s, tplane));
        if (!crossing) {
          // Parallel to the plane: the side of the origin, or both when the ray may lie in (or cross) the plane
          // (also when the crossing overflows float).
          if (d == 0.0f && o < s) {
            node = below;
          } else if (d == 0.0f && o > s) {
            node = above;
          } else {
            stack[top++] = {above, tnear, tfar};
            node = below;
          }
          continue;
        }
        // Near child first: below when the ray runs towards +axis.
        const std::uint32_t near_child = d > 0.0f ? below : above, far_child = d > 0.0f ? above : below;
        const bool visit_near = tplane + slack >= tnear, visit_far = tplane - slack <= tfar;
        if (visit_near && visit_far) {
          stack[top++] = {far_child, std::max(tnear, tplane - slack), tfar};
          node = near_child;
          tfar = std::min(tfar, tplane + slack);
        } else if (visit_near) {
          node = near_child;
        } else {
          node = far_child;
        }
        continue;
      }
      if (n.count() > 0 && leaf(n.first(), n.count(), t_best)) return;
    }
    if (top == 0) return;
    --top;
    node = stack[top].node;
    tnear = stack[top].tnear;
    tfar = stack[top].tfar;
  }
}

}  // namespace mq::detail
