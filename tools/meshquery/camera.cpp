#include "camera.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace mqcli {

mq::Vec3 normalize(mq::Vec3 v) {
  const float l = mq::length(v);
  return l > 0 ? v * (1.0f / l) : v;
}

Camera Camera::framing(const mq::Aabb& box, mq::Vec3 view, float fov_degrees) {
  Camera c;
  c.fov_degrees = fov_degrees;
  c.target = (box.lo + box.hi) * 0.5f;
  const float radius = std::max(0.5f * mq::length(box.extent()), 1e-6f);
  const float half = 0.5f * fov_degrees * std::numbers::pi_v<float> / 180.0f;
  c.eye = c.target + normalize(view) * (radius / std::sin(half) * 0.85f);
  return c;
}

std::vector<mq::Ray> Camera::primary_rays(int width, int height) const {
  const mq::Vec3 forward = normalize(target - eye);
  const mq::Vec3 right = normalize(mq::cross(forward, up));
  const mq::Vec3 true_up = mq::cross(right, forward);
  const float half_h = std::tan(0.5f * fov_degrees * std::numbers::pi_v<float> / 180.0f);
  const float half_w = half_h * static_cast<float>(width) / static_cast<float>(height);
  std::vector<mq::Ray> rays(static_cast<std::size_t>(width) * height);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const float sx = (2.0f * (x + 0.5f) / width - 1.0f) * half_w;
      const float sy = (1.0f - 2.0f * (y + 0.5f) / height) * half_h;
      rays[static_cast<std::size_t>(y) * width + x] = {eye, normalize(forward + right * sx + true_up * sy), 0.0f,
                                                       mq::inf};
    }
  return rays;
}

}  // namespace mqcli
