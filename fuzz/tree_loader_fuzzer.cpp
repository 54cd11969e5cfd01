// libFuzzer target: the tree-file loader, then queries on whatever it accepts. Any input must either load (and then
// answer every query without a sanitizer report) or throw mq::Error.
#include <cstddef>
#include <cstdint>
#include <span>

#include "meshquery/meshquery.hpp"

namespace {

// A few rays and points around (and through) the scene's vertices.
void query(const mq::Scene& scene) {
  const mq::Mesh& mesh = scene.mesh();
  (void)scene.stats();
  mq::Vec3 targets[4] = {{0, 0, 0}, {1, 1, 1}, {-1, 0.5f, 2}, {0.25f, -3, 0.5f}};
  for (std::size_t i = 0; i < mesh.vertex_count() && i < 4; ++i) targets[i] = mesh.positions()[i];
  mq::Ray rays[8];
  for (int i = 0; i < 8; ++i) {
    const mq::Vec3 t = targets[i % 4];
    const mq::Vec3 o = t + mq::Vec3{3.0f + static_cast<float>(i), 1.5f, -2.0f * static_cast<float>(i % 3)};
    rays[i] = {o, t - o, 0.0f, mq::inf};
  }
  mq::Hit hits[8];
  std::uint8_t occluded[8];
  const mq::QueryOptions single_thread{mq::Kernel::automatic, 1};
  scene.intersect(rays, hits, single_thread);
  scene.occluded(rays, occluded, single_thread);
  for (const mq::Vec3& p : targets) {
    (void)scene.closest_point(p + mq::Vec3{0.1f, 0.2f, 0.3f});
    (void)scene.closest_point(p, 0.5f);
    (void)scene.triangles_within(p, 0.25f);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const mq::Scene scene = mq::load_scene_from_memory(std::as_bytes(std::span(data, size)), "fuzz.tree");
    query(scene);
  } catch (const mq::Error&) {
    // rejected: the expected outcome for almost every input
  }
  return 0;
}
