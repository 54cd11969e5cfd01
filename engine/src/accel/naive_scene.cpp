// PLACEHOLDER (foundation issue, geometry work): naive and single-bounding-box baselines.
#include "scene_impl.hpp"

namespace mq::detail {
std::shared_ptr<const SceneImpl> make_naive_scene(Mesh, const BuildOptions&) {
  throw Error("naive structure: not implemented yet");
}
std::shared_ptr<const SceneImpl> make_bbox_scene(Mesh, const BuildOptions&) {
  throw Error("bbox structure: not implemented yet");
}
}  // namespace mq::detail
