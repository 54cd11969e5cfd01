// Inside/outside and signed distance for closed meshes, at the Scene level: inside <=> |generalized winding
// number| > 1/2 (query/winding_number.hpp). The BVH decides it hierarchically with a rigorous error bound
// (query/winding_number_tree.hpp); the other structures sum over every triangle. The magnitude of the signed
// distance is the scene's closest-point distance.
#include <cmath>

#include "meshquery/scene.hpp"
#include "query/winding_number.hpp"
#include "scene_impl.hpp"

namespace mq {

bool detail::SceneImpl::contains(Vec3 p) const { return std::fabs(detail::winding_number(mesh(), p)) > 0.5; }

bool Scene::contains(Vec3 p) const {
  if (!is_finite(p) || mesh().empty()) return false;
  return impl_->contains(p);  // either consistent orientation
}

float Scene::signed_distance(Vec3 p) const {
  const ClosestPoint c = closest_point(p);
  if (!c.is_found()) return inf;  // no finite triangle, or p not finite
  if (c.distance == 0.0f) return 0.0f;
  return contains(p) ? -c.distance : c.distance;
}

}  // namespace mq
