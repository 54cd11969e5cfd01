#include "scene_impl.hpp"

#include "build/executor.hpp"

namespace mq::detail {

void SceneImpl::intersect(std::span<const Ray> rays, std::span<Hit> hits, const QueryOptions& options) const {
  with_threads(options.threads, [&] {
    parallel_for(rays.size(), 256, [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) hits[i] = intersect(rays[i]);
    });
  });
}

void SceneImpl::occluded(std::span<const Ray> rays, std::span<std::uint8_t> out, const QueryOptions& options) const {
  with_threads(options.threads, [&] {
    parallel_for(rays.size(), 256, [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) out[i] = occluded(rays[i]) ? 1 : 0;
    });
  });
}

void SceneImpl::closest_points(std::span<const Vec3> points, std::span<ClosestPoint> out, float max_dist,
                               const QueryOptions& options) const {
  with_threads(options.threads, [&] {
    parallel_for(points.size(), 64, [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i)
        out[i] = is_finite(points[i]) ? closest_point(points[i], max_dist) : ClosestPoint{};
    });
  });
}

}  // namespace mq::detail
