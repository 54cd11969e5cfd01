// Inside/outside and signed distance for closed meshes, at the Scene level so every structure answers them the
// same way: inside <=> generalized winding number > 1/2 (query/winding_number.hpp); the magnitude of the signed
// distance is the scene's closest-point distance.
#include <cmath>

#include "meshquery/scene.hpp"
#include "query/winding_number.hpp"

namespace mq {

bool Scene::contains(Vec3 p) const {
  if (!is_finite(p) || mesh().empty()) return false;
  return std::fabs(detail::winding_number(mesh(), p)) > 0.5;  // either consistent orientation
}

float Scene::signed_distance(Vec3 p) const {
  const ClosestPoint c = closest_point(p);
  if (!c.is_found()) return inf;  // no finite triangle, or p not finite
  if (c.distance == 0.0f) return 0.0f;
  return contains(p) ? -c.distance : c.distance;
}

}  // namespace mq
