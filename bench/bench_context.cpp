#include "bench_context.hpp"

#include <map>
#include <stdexcept>

#include "bench_queries.hpp"
#include "bench_registry.hpp"
#include "meshquery/io.hpp"

#if MQB_HAVE_EMBREE
#include "ref_embree_tree.hpp"
#endif

namespace mqb {
namespace {

struct SceneState {
  std::string name;
  std::optional<mq::Mesh> mesh;
  std::map<std::pair<int, int>, MqScene> mq;
  std::map<int, MqScene> bvh8_images;  // by TreeSource
  std::map<std::string, std::vector<mq::Ray>> rays;
  std::optional<std::vector<mq::Vec3>> points;
#if MQB_HAVE_EMBREE
  std::map<std::pair<int, bool>, std::unique_ptr<EmbreeRef>> embree;
#endif
};

SceneState& state_for(const std::string& scene) {
  static std::unique_ptr<SceneState> current;
  if (!current || current->name != scene) {
    current.reset();  // free the previous scene's structures first
    current = std::make_unique<SceneState>();
    current->name = scene;
  }
  return *current;
}

}  // namespace

void focus_scene(const std::string& scene) { state_for(scene); }

const mq::Mesh& mq_mesh(const std::string& scene) {
  SceneState& s = state_for(scene);
  if (!s.mesh) {
    const BenchMesh& m = bench_mesh(scene);
    s.mesh = mq::Mesh::from_indexed(m.positions, m.indices);
  }
  return *s.mesh;
}

const MqScene& mq_scene(const std::string& scene, mq::Structure structure, int width) {
  SceneState& s = state_for(scene);
  const auto key = std::make_pair(static_cast<int>(structure), width);
  if (auto it = s.mq.find(key); it != s.mq.end()) return it->second;
  MqScene out;
  try {
    out.scene = mq::Scene::build(mq_mesh(scene), mq::BuildOptions{.structure = structure, .width = width});
  } catch (const std::exception& e) {
    out.error = e.what();
  }
  return s.mq.emplace(key, std::move(out)).first->second;
}

const MqScene& mq_bvh8_image(const std::string& scene, TreeSource source) {
  SceneState& s = state_for(scene);
  const int key = static_cast<int>(source);
  if (auto it = s.bvh8_images.find(key); it != s.bvh8_images.end()) return it->second;
  MqScene out;
  try {
    if (source == TreeSource::meshquery) {
      const MqScene& built = mq_scene(scene, mq::Structure::bvh, 8);
      if (!built.scene) throw std::runtime_error(built.error);
      out.scene = mq::load_scene_from_memory(mq::serialize_scene(*built.scene), scene + " bvh8",
                                             {.validation = mq::Validation::full, .threads = 0});
    } else {
#if MQB_HAVE_EMBREE
      out.scene = embree_tree_scene(mq_mesh(scene));
#else
      throw std::runtime_error("Embree 3 not found: no Embree-built tree");
#endif
    }
  } catch (const std::exception& e) {
    out.error = e.what();
  }
  return s.bvh8_images.emplace(key, std::move(out)).first->second;
}

const std::vector<mq::Ray>& query_rays(const std::string& scene, const std::string& kind) {
  SceneState& s = state_for(scene);
  if (auto it = s.rays.find(kind); it != s.rays.end()) return it->second;
  const BenchMesh& m = bench_mesh(scene);
  const bool quick = config().quick;
  std::vector<mq::Ray> rays;
  if (kind == "camera")
    rays = camera_rays(m, quick ? 256 : 1024);
  else if (kind == "random")
    rays = random_rays(m, quick ? (1u << 14) : (1u << 18), 7);
  else
    rays = shadow_rays(m, quick ? (1u << 14) : (1u << 18), 11);
  return s.rays.emplace(kind, std::move(rays)).first->second;
}

const std::vector<mq::Vec3>& query_points(const std::string& scene) {
  SceneState& s = state_for(scene);
  if (!s.points) s.points = random_points(bench_mesh(scene), config().quick ? (1u << 10) : (1u << 13), 13);
  return *s.points;
}

#if MQB_HAVE_EMBREE
const EmbreeRef& embree_scene(const std::string& scene, EmbreeQuality quality, bool robust) {
  SceneState& s = state_for(scene);
  auto& slot = s.embree[{static_cast<int>(quality), robust}];
  if (!slot) slot = std::make_unique<EmbreeRef>(bench_mesh(scene), quality, robust, config().max_threads);
  return *slot;
}
#endif

std::string structure_label(mq::Structure structure, int width) {
  if (structure == mq::Structure::bvh) return "bvh" + std::to_string(width);
  return mq::to_string(structure);
}

}  // namespace mqb
