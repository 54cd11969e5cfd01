// KD-tree ray queries: front-to-back traversal with a t-interval stack (Havran 2000; pbrt-v3 KdTreeAccel::Intersect),
// stopping at the first entry that starts beyond the closest hit so far.
//
// Robustness. Triangles are referenced from every leaf their (conservative) clipped bounds touch, and a hit is
// accepted from whichever leaf finds it: every triangle a leaf tests is a real hit candidate, and the closest one
// under the tie rule (smaller t, then smaller prim id) wins exactly as in the naive loop. What must never happen is
// skipping the leaf that holds the winner, so all plane decisions are widened by a rounding slack: a child is
// visited unless the ray is clearly outside it, and a popped entry is skipped only when it clearly starts after the
// best hit.
#include <cmath>

#include "kdtree/kd_ray.hpp"
#include "kdtree/kdtree_scene.hpp"

namespace mq::detail {

Hit KdTreeScene::intersect(const Ray& ray) const {
  Hit best;
  const KdRay kr(ray);
  if (!kr.valid) return best;
  kd_traverse(arrays_, kr, [&](std::uint32_t first, std::uint32_t count, float& t_best) {
    for (std::uint32_t i = first; i < first + count; ++i) {
      const std::uint32_t prim = arrays_.prim_indices[i];
      Hit h;
      if (!kr.hit_triangle(mesh().triangle(prim), prim, h)) continue;
      if (h.t < best.t || (h.t == best.t && prim < best.prim)) best = h;
    }
    t_best = best.t;
    return false;
  });
  return best;
}

bool KdTreeScene::occluded(const Ray& ray) const {
  const KdRay kr(ray);
  if (!kr.valid) return false;
  bool hit = false;
  kd_traverse(arrays_, kr, [&](std::uint32_t first, std::uint32_t count, float&) {
    for (std::uint32_t i = first; i < first + count; ++i) {
      const std::uint32_t prim = arrays_.prim_indices[i];
      Hit h;
      if (kr.hit_triangle(mesh().triangle(prim), prim, h)) return hit = true;
    }
    return false;
  });
  return hit;
}

}  // namespace mq::detail
