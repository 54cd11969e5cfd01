// KD-tree ray queries: front-to-back traversal with a t-interval stack (Havran 2000; pbrt-v3 KdTreeAccel::Intersect),
// stopping at the first entry that starts beyond the closest hit so far.
//
// Robustness. Triangles are referenced from every leaf their (conservative) clipped bounds touch, and a hit is
// accepted from whichever leaf finds it: every triangle a leaf tests is a real hit candidate, and the closest one
// under the tie rule (smaller t, then smaller prim id) wins exactly as in the naive loop. What must never happen is
// skipping the leaf that holds the winner, so all plane decisions are widened by a rounding slack: a child is
// visited unless the ray is clearly outside it, and a popped entry is skipped only when it clearly starts after the
// best hit.
#include <algorithm>
#include <cmath>
#include <iterator>

#include "kdtree/kd_ray.hpp"
#include "kdtree/kdtree_scene.hpp"

namespace mq::detail {

namespace {

// A per-ray, direct-mapped mailbox (Amanatides, Woo 1987; Havran 2000): the last triangle tested in each of 32 slots,
// so a triangle met again in the next leaves is not retested. Skipping is exact: a retest would give the same answer.
class Mailbox {
 public:
  Mailbox() { std::fill(std::begin(slot_), std::end(slot_), invalid_prim); }
  /// True when `prim` was tested already; otherwise records it.
  bool seen(std::uint32_t prim) {
    std::uint32_t& s = slot_[prim & 31u];
    if (s == prim) return true;
    s = prim;
    return false;
  }

 private:
  std::uint32_t slot_[32];
};

}  // namespace

Hit KdTreeScene::intersect(const Ray& ray) const {
  Hit best;
  KdRay kr(ray);
  Mailbox mailbox;
  kd_traverse(arrays_, kr, [&](std::uint32_t first, std::uint32_t count, float& t_best) {
    for (std::uint32_t i = first; i < first + count; ++i) {
      const std::uint32_t prim = arrays_.prim_indices[i];
      if (mailbox.seen(prim)) continue;
      const Triangle tri = mesh().triangle(prim);
      TriangleHitT h;
      // The naive loop's rule: smallest t, then the smallest prim id (a triangle may be met in several leaves).
      if (intersect_watertight(kr.w, tri.v0, tri.v1, tri.v2, kr.w.tmax, h) &&
          (h.t < best.t || (h.t == best.t && prim < best.prim)))
        best = {h.t, prim, h.u, h.v};
    }
    t_best = best.t;
    return false;
  });
  return best;
}

bool KdTreeScene::occluded(const Ray& ray) const {
  KdRay kr(ray);
  Mailbox mailbox;
  bool hit = false;
  kd_traverse(arrays_, kr, [&](std::uint32_t first, std::uint32_t count, float&) {
    for (std::uint32_t i = first; i < first + count && !hit; ++i) {
      const std::uint32_t prim = arrays_.prim_indices[i];
      if (mailbox.seen(prim)) continue;
      const Triangle tri = mesh().triangle(prim);
      TriangleHitT h;
      hit = intersect_watertight(kr.w, tri.v0, tri.v1, tri.v2, kr.w.tmax, h);
    }
    return hit;
  });
  return hit;
}

}  // namespace mq::detail
