// PLACEHOLDER (acceleration-structures issue): BVH build, stats.
#include "bvh/bvh_scene.hpp"

namespace mq::detail {
template <int W>
std::shared_ptr<const BvhScene<W>> BvhScene<W>::build(Mesh, const BuildOptions&) {
  throw Error("bvh: not implemented yet");
}
template <int W>
SceneStats BvhScene<W>::stats() const { return {}; }
template <int W>
Hit BvhScene<W>::intersect_reference(const Ray&) const { throw Error("bvh: not implemented yet"); }
template <int W>
bool BvhScene<W>::occluded_reference(const Ray&) const { throw Error("bvh: not implemented yet"); }

template class BvhScene<4>;
template class BvhScene<8>;

std::shared_ptr<const SceneImpl> make_bvh_scene(Mesh mesh, const BuildOptions& options) {
  if (options.width == 4) return BvhScene<4>::build(std::move(mesh), options);
  return BvhScene<8>::build(std::move(mesh), options);
}
}  // namespace mq::detail
