#pragma once
// Per-scene state shared by the cases of one scene, built on first use and dropped when the run moves on to the
// next scene (cases are registered scene by scene): meshquery scenes, reference scenes, query sets.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bench_mesh.hpp"
#include "meshquery/scene.hpp"

#if MQB_HAVE_EMBREE
#include "ref_embree.hpp"
#endif

namespace mqb {

/// Drops every cached object that belongs to another scene than `scene`.
void focus_scene(const std::string& scene);

/// The scene's mesh as an mq::Mesh (copied once).
const mq::Mesh& mq_mesh(const std::string& scene);

/// A meshquery scene built with all threads, or the build's error message (a placeholder not implemented yet).
struct MqScene {
  std::optional<mq::Scene> scene;
  std::string error;
};
const MqScene& mq_scene(const std::string& scene, mq::Structure structure, int width);

/// Whose builder made a tree: meshquery's (binned SAH, the default options) or Embree's (rtcBuildBVH, medium
/// quality, the same leaf cost model; ref_embree_tree.hpp).
enum class TreeSource { meshquery, embree };

/// A BVH8 scene whose tree `source` built, loaded from its tree-file image with full validation: both sources in
/// the same form (memory from the loader), so traces on them differ only by the tree.
const MqScene& mq_bvh8_image(const std::string& scene, TreeSource source);

/// The query sets: "camera", "random", "shadow" rays; points.
const std::vector<mq::Ray>& query_rays(const std::string& scene, const std::string& kind);
const std::vector<mq::Vec3>& query_points(const std::string& scene);

#if MQB_HAVE_EMBREE
/// An Embree scene built with all threads.
const EmbreeRef& embree_scene(const std::string& scene, EmbreeQuality quality, bool robust);
#endif

/// "bvh8", "bvh4", "kdtree", "naive".
std::string structure_label(mq::Structure structure, int width);

/// Runs `fn` (a meshquery call); on mq::Error or std::exception calls state.SkipWithError and returns false.
template <class State, class Fn>
bool try_mq(State& state, const Fn& fn) {
  try {
    fn();
    return true;
  } catch (const std::exception& e) {
    state.SkipWithError((std::string("meshquery: ") + e.what()).c_str());
    return false;
  }
}

}  // namespace mqb
