// PLACEHOLDER until the geometry work lands closest_point_on_triangle on main.
#include "kdtree/kdtree_scene.hpp"
namespace mq::detail {
ClosestPoint KdTreeScene::closest_point(Vec3, float) const {
  throw Error("kdtree: closest_point not implemented yet (waiting for closest_point_on_triangle)");
}
void KdTreeScene::triangles_within(Vec3, float, std::vector<std::uint32_t>&) const {
  throw Error("kdtree: triangles_within not implemented yet (waiting for closest_point_on_triangle)");
}
}  // namespace mq::detail
