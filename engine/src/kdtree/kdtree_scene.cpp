// PLACEHOLDER (acceleration-structures issue): KD-tree.
#include "scene_impl.hpp"

namespace mq::detail {
std::shared_ptr<const SceneImpl> make_kdtree_scene(Mesh, const BuildOptions&) {
  throw Error("kdtree: not implemented yet");
}
}  // namespace mq::detail
