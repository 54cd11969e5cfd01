#pragma once
// A pinhole camera for `render`: one primary ray per pixel through the pixel centre.
#include <vector>

#include <meshquery/types.hpp>

namespace mqcli {

struct Camera {
  mq::Vec3 eye, target, up{0, 1, 0};
  float fov_degrees = 40.0f;  ///< vertical field of view

  /// Frames `box` from the direction `view` (eye = centre + distance * view) so the whole box is visible.
  static Camera framing(const mq::Aabb& box, mq::Vec3 view, float fov_degrees);

  /// width * height rays, row-major from the top-left pixel; unit directions, t in [0, inf].
  std::vector<mq::Ray> primary_rays(int width, int height) const;
};

mq::Vec3 normalize(mq::Vec3 v);

}  // namespace mqcli
