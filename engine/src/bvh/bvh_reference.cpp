// The scalar reference traversal of the W-wide BVH: plain C++, one child at a time, written to be read (in the
// manner of pbrt-v4's BVHAggregate::Intersect). The SIMD kernels are tested against it, and it is tested against
// the naive baseline ray by ray.
#include <algorithm>
#include <cmath>

#include "bvh/bvh_scene.hpp"
#include "math/watertight.hpp"

namespace mq::detail {
namespace {

/// Per-ray constants of the box test.
struct BoxRay {
  Vec3 origin, direction;
  float tmin, inv_length;
};

/// Conservative slab test of one child box. The computed interval is widened by a margin proportional to the
/// distance from the origin to the box's farthest corner (in units of the direction's length): the rounding error
/// of both the slab distances and the watertight triangle t (a few ulp of max |v - origin| / |d|) is far below it,
/// so a triangle that the exact test hits inside [tmin, tmax] is never culled with its box.
bool hit_box(const BoxRay& r, const float lo[3], const float hi[3], float tmax, float& tnear) {
  float t0 = -inf, t1 = inf;
  double reach2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    if (!(lo[k] <= hi[k])) return false;  // an empty lane
    const float o = r.origin[k], d = r.direction[k];
    const double far = std::max(std::fabs(double(lo[k]) - o), std::fabs(double(hi[k]) - o));
    reach2 += far * far;
    if (d == 0.0f) {
      if (o < lo[k] || o > hi[k]) return false;  // parallel to the slab and outside it
      continue;
    }
    float ta = (lo[k] - o) / d, tb = (hi[k] - o) / d;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  const float margin = float(0x1p-16 * std::sqrt(reach2) * r.inv_length) + 0x1p-126f;
  tnear = t0 - margin;
  return t0 - margin <= t1 + margin && t0 - margin <= tmax && t1 + margin >= r.tmin;
}

/// Visits the leaves whose boxes the ray reaches within [tmin, tmax()], nearest child first. `leaf(first_block,
/// block_count)` tests a leaf's triangles (shrinking tmax() for closest hits) and returns true to stop at once.
template <int W, class TMax, class Leaf>
void traverse(const BvhArrays<W>& a, const Ray& ray, TMax tmax, Leaf leaf) {
  if (a.nodes.empty()) return;
  const BoxRay r{ray.origin, ray.direction, ray.tmin, 1.0f / length(ray.direction)};
  struct Entry {
    std::uint32_t node;
    float tnear;
  };
  Entry stack[128 * W];  // depth is bounded by the builder (< 100 levels, each leaving < W pending siblings)
  int top = 0;
  stack[top++] = {0, ray.tmin};
  while (top > 0) {
    // Pop the next node; skip it if a closer hit was found since it was pushed.
    const Entry e = stack[--top];
    if (e.tnear > tmax()) continue;
    const WideNode<W>& n = a.nodes[e.node];
    // Test every child box; collect the hit ones with their entry distances.
    Entry hits[W];
    int count = 0;
    for (int i = 0; i < W; ++i) {
      if (ChildRef::is_empty(n.child[i])) continue;
      const float lo[3] = {n.lo_x[i], n.lo_y[i], n.lo_z[i]}, hi[3] = {n.hi_x[i], n.hi_y[i], n.hi_z[i]};
      float tnear;
      if (hit_box(r, lo, hi, tmax(), tnear)) hits[count++] = {n.child[i], tnear};
    }
    // Nearest first: leaves are tested at once in that order; inner children are pushed far to near.
    for (int i = 1; i < count; ++i)  // insertion sort of at most W entries
      for (int j = i; j > 0 && hits[j].tnear < hits[j - 1].tnear; --j) std::swap(hits[j], hits[j - 1]);
    for (int i = 0; i < count; ++i) {
      const std::uint32_t ref = hits[i].node;
      if (!ChildRef::is_leaf(ref) || hits[i].tnear > tmax()) continue;
      if (leaf(ChildRef::first_block(ref), ChildRef::block_count(ref))) return;
    }
    for (int i = count - 1; i >= 0; --i)
      if (ChildRef::is_inner(hits[i].node)) stack[top++] = {ChildRef::node_index(hits[i].node), hits[i].tnear};
  }
}

}  // namespace

template <int W>
Hit BvhScene<W>::intersect_reference(const Ray& ray) const {
  Hit best;
  const WatertightRay w = make_watertight_ray(ray);
  if (!w.valid) return best;
  float tmax = w.tmax;
  traverse(arrays_, ray, [&] { return tmax; }, [&](std::uint32_t first, std::uint32_t count) {
    for (std::uint32_t b = first; b < first + count; ++b) {
      const TriangleBlock<W>& blk = arrays_.blocks[b];
      for (int l = 0; l < W; ++l) {
        if (blk.prim[l] == invalid_prim) continue;  // padding lane
        TriangleHitT h;
        const Vec3 v0{blk.v0_x[l], blk.v0_y[l], blk.v0_z[l]}, v1{blk.v1_x[l], blk.v1_y[l], blk.v1_z[l]},
            v2{blk.v2_x[l], blk.v2_y[l], blk.v2_z[l]};
        if (!intersect_watertight(w, v0, v1, v2, tmax, h)) continue;
        // Same policy as the naive baseline: smallest t, then lowest prim id.
        if (!best.is_hit() || h.t < best.t || (h.t == best.t && blk.prim[l] < best.prim)) {
          best = {h.t, blk.prim[l], h.u, h.v};
          tmax = h.t;
        }
      }
    }
    return false;
  });
  return best;
}

template <int W>
bool BvhScene<W>::occluded_reference(const Ray& ray) const {
  const WatertightRay w = make_watertight_ray(ray);
  if (!w.valid) return false;
  bool found = false;
  traverse(arrays_, ray, [&] { return w.tmax; }, [&](std::uint32_t first, std::uint32_t count) {
    for (std::uint32_t b = first; b < first + count; ++b) {
      const TriangleBlock<W>& blk = arrays_.blocks[b];
      for (int l = 0; l < W; ++l) {
        if (blk.prim[l] == invalid_prim) continue;
        TriangleHitT h;
        const Vec3 v0{blk.v0_x[l], blk.v0_y[l], blk.v0_z[l]}, v1{blk.v1_x[l], blk.v1_y[l], blk.v1_z[l]},
            v2{blk.v2_x[l], blk.v2_y[l], blk.v2_z[l]};
        if (intersect_watertight(w, v0, v1, v2, w.tmax, h)) return found = true;
      }
    }
    return false;
  });
  return found;
}

template Hit BvhScene<4>::intersect_reference(const Ray&) const;
template Hit BvhScene<8>::intersect_reference(const Ray&) const;
template bool BvhScene<4>::occluded_reference(const Ray&) const;
template bool BvhScene<8>::occluded_reference(const Ray&) const;

}  // namespace mq::detail
