// PLACEHOLDER (closest-point issue).
#include "bvh/bvh_scene.hpp"

namespace mq::detail {
template <int W>
ClosestPoint BvhScene<W>::closest_point(Vec3, float) const { throw Error("bvh closest_point: not implemented yet"); }
template <int W>
void BvhScene<W>::triangles_within(Vec3, float, std::vector<std::uint32_t>&) const {
  throw Error("bvh triangles_within: not implemented yet");
}
template ClosestPoint BvhScene<4>::closest_point(Vec3, float) const;
template ClosestPoint BvhScene<8>::closest_point(Vec3, float) const;
template void BvhScene<4>::triangles_within(Vec3, float, std::vector<std::uint32_t>&) const;
template void BvhScene<8>::triangles_within(Vec3, float, std::vector<std::uint32_t>&) const;
}  // namespace mq::detail
