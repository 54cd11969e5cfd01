// The naive structure: every finite triangle for every query. O(N) per query; the oracle for the others.
#include <chrono>

#include "accel/brute_force.hpp"
#include "scene_impl.hpp"

namespace mq::detail {
namespace {

class NaiveScene final : public SceneImpl {
 public:
  explicit NaiveScene(Mesh mesh) : SceneImpl(std::move(mesh)) {
    const auto start = std::chrono::steady_clock::now();
    prims_ = finite_triangles(this->mesh());
    build_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

  Structure structure() const override { return Structure::naive; }
  SceneStats stats() const override {
    return prim_list_stats(Structure::naive, mesh(), prims_.size(), 0, build_seconds_);
  }

  Hit intersect(const Ray& ray) const override { return brute_force_intersect(mesh(), prims_, ray); }
  bool occluded(const Ray& ray) const override { return brute_force_occluded(mesh(), prims_, ray); }
  ClosestPoint closest_point(Vec3 p, float max_dist) const override {
    return brute_force_closest_point(mesh(), prims_, p, max_dist);
  }
  void triangles_within(Vec3 p, float radius, std::vector<std::uint32_t>& out) const override {
    brute_force_triangles_within(mesh(), prims_, p, radius, out);
  }

 private:
  std::vector<std::uint32_t> prims_;  // finite triangles, ascending
  double build_seconds_ = 0.0;
};

}  // namespace

std::shared_ptr<const SceneImpl> make_naive_scene(Mesh mesh, const BuildOptions&) {
  return std::make_shared<NaiveScene>(std::move(mesh));
}

}  // namespace mq::detail
