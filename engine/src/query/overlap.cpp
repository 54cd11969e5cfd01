// PLACEHOLDER (mesh-mesh issue).
#include "scene_impl.hpp"

namespace mq {
std::vector<PrimPair> collide(const Scene&, const Scene&, const Transform&, const QueryOptions&) {
  throw Error("collide: not implemented yet");
}
bool intersects(const Scene&, const Scene&, const Transform&) { throw Error("intersects: not implemented yet"); }
std::vector<PrimPair> self_intersections(const Scene&, const QueryOptions&) {
  throw Error("self_intersections: not implemented yet");
}
float Scene::signed_distance(Vec3) const { throw Error("signed_distance: not implemented yet"); }
bool Scene::contains(Vec3) const { throw Error("contains: not implemented yet"); }
}  // namespace mq
