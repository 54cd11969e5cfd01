// The bbox structure: one bounding box around all finite triangles; queries that miss it (or are farther from it
// than their range) are rejected at once, the others run the brute-force loops. The rejection is conservative: it
// never rejects a query the naive structure would answer (the box is padded and the ray interval widened by far
// more than their rounding errors).
#include <algorithm>
#include <chrono>
#include <cmath>

#include "accel/brute_force.hpp"
#include "math/ray_aabb.hpp"
#include "math/watertight.hpp"
#include "scene_impl.hpp"

namespace mq::detail {
namespace {

/// Distance from p to the box in double (0 inside).
double box_distance(Vec3 p, const Aabb& b) {
  double d2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double lo = double(b.lo[k]) - p[k], hi = double(p[k]) - b.hi[k];
    const double e = std::max({lo, hi, 0.0});
    d2 += e * e;
  }
  return std::sqrt(d2);
}

class BboxScene final : public SceneImpl {
 public:
  explicit BboxScene(Mesh mesh) : SceneImpl(std::move(mesh)) {
    const auto start = std::chrono::steady_clock::now();
    prims_ = finite_triangles(this->mesh());
    for (std::uint32_t prim : prims_) {
      const Triangle t = this->mesh().triangle(prim);
      box_.grow(t.v0);
      box_.grow(t.v1);
      box_.grow(t.v2);
    }
    if (!box_.is_empty()) {  // pad by 2^-16 of the largest magnitude, at least the smallest normal float
      float m = 0.0f;
      for (int k = 0; k < 3; ++k) m = std::max({m, std::fabs(box_.lo[k]), std::fabs(box_.hi[k])});
      const float pad = std::max(m * 0x1p-16f, 1e-30f);
      box_.lo = box_.lo - Vec3{pad, pad, pad};
      box_.hi = box_.hi + Vec3{pad, pad, pad};
    }
    build_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

  Structure structure() const override { return Structure::bbox; }
  SceneStats stats() const override {
    return prim_list_stats(Structure::bbox, mesh(), prims_.size(), sizeof(Aabb), build_seconds_);
  }

  Hit intersect(const Ray& ray) const override {
    return may_hit(ray) ? brute_force_intersect(mesh(), prims_, ray) : Hit{};
  }
  bool occluded(const Ray& ray) const override { return may_hit(ray) && brute_force_occluded(mesh(), prims_, ray); }
  ClosestPoint closest_point(Vec3 p, float max_dist) const override {
    if (box_.is_empty() || !is_finite(p) || box_distance(p, box_) > double(max_dist)) return {};
    return brute_force_closest_point(mesh(), prims_, p, max_dist);
  }
  void triangles_within(Vec3 p, float radius, std::vector<std::uint32_t>& out) const override {
    if (box_.is_empty() || !is_finite(p) || box_distance(p, box_) > double(radius)) return;
    brute_force_triangles_within(mesh(), prims_, p, radius, out);
  }

 private:
  bool may_hit(const Ray& ray) const {
    if (box_.is_empty() || !ray_is_valid(ray)) return false;
    Ray unbounded = ray;  // the box interval over the whole line, then widened, then clipped to [tmin, tmax]
    unbounded.tmin = -inf;
    unbounded.tmax = inf;
    float tnear, tfar;
    if (!slab_test(unbounded, box_, tnear, tfar)) return false;
    const float slack = 0x1p-16f * (std::fabs(tnear) + std::fabs(tfar));
    return tnear - slack <= ray.tmax && tfar + slack >= ray.tmin;
  }

  std::vector<std::uint32_t> prims_;  // finite triangles, ascending
  Aabb box_;                          // padded bounds of prims_
  double build_seconds_ = 0.0;
};

}  // namespace

std::shared_ptr<const SceneImpl> make_bbox_scene(Mesh mesh, const BuildOptions&) {
  return std::make_shared<BboxScene>(std::move(mesh));
}

}  // namespace mq::detail
