// PLACEHOLDER (ray-kernels issue): SIMD single-ray, packet and batch kernels.
#include "bvh/bvh_scene.hpp"

namespace mq::detail {
template <int W>
Hit BvhScene<W>::intersect(const Ray& ray) const { return intersect_reference(ray); }
template <int W>
bool BvhScene<W>::occluded(const Ray& ray) const { return occluded_reference(ray); }
template <int W>
void BvhScene<W>::intersect(std::span<const Ray> rays, std::span<Hit> hits, const QueryOptions& o) const {
  SceneImpl::intersect(rays, hits, o);
}
template <int W>
void BvhScene<W>::occluded(std::span<const Ray> rays, std::span<std::uint8_t> out, const QueryOptions& o) const {
  SceneImpl::occluded(rays, out, o);
}
#define MQ_INSTANTIATE(W)                                                                                  \
  template Hit BvhScene<W>::intersect(const Ray&) const;                                                   \
  template bool BvhScene<W>::occluded(const Ray&) const;                                                   \
  template void BvhScene<W>::intersect(std::span<const Ray>, std::span<Hit>, const QueryOptions&) const;   \
  template void BvhScene<W>::occluded(std::span<const Ray>, std::span<std::uint8_t>, const QueryOptions&) const;
MQ_INSTANTIATE(4)
MQ_INSTANTIATE(8)
}  // namespace mq::detail
