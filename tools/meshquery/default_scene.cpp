#include "default_scene.hpp"

#include <cmath>
#include <numbers>
#include <vector>

namespace mqcli {
namespace {

struct Builder {
  std::vector<mq::Vec3> positions;
  std::vector<std::uint32_t> indices;

  std::uint32_t vertex(mq::Vec3 p) {
    positions.push_back(p);
    return static_cast<std::uint32_t>(positions.size() - 1);
  }
  // A (u, v) grid of (nu + 1) x (nv + 1) vertices from `at(u, v)`, two triangles per cell.
  template <class F>
  void grid(int nu, int nv, F&& at) {
    const std::uint32_t base = static_cast<std::uint32_t>(positions.size());
    for (int j = 0; j <= nv; ++j)
      for (int i = 0; i <= nu; ++i) vertex(at(static_cast<float>(i) / nu, static_cast<float>(j) / nv));
    const auto id = [&](int i, int j) { return base + static_cast<std::uint32_t>(j * (nu + 1) + i); };
    for (int j = 0; j < nv; ++j)
      for (int i = 0; i < nu; ++i) {
        indices.insert(indices.end(), {id(i, j), id(i + 1, j), id(i + 1, j + 1)});
        indices.insert(indices.end(), {id(i, j), id(i + 1, j + 1), id(i, j + 1)});
      }
  }
};

constexpr float two_pi = 2.0f * std::numbers::pi_v<float>;
constexpr float pi = std::numbers::pi_v<float>;

void sphere(Builder& b, mq::Vec3 c, float r, int segments) {
  b.grid(segments, segments / 2, [&](float u, float v) {
    const float phi = two_pi * u, theta = pi * v;
    return mq::Vec3{c.x + r * std::sin(theta) * std::cos(phi), c.y + r * std::cos(theta),
                    c.z + r * std::sin(theta) * std::sin(phi)};
  });
}

// A torus around the axis `tilt` radians from vertical (rotated about z).
void torus(Builder& b, mq::Vec3 c, float major, float minor, float tilt, int segments) {
  const float ct = std::cos(tilt), st = std::sin(tilt);
  b.grid(segments, segments / 3, [&](float u, float v) {
    const float a = two_pi * u, t = two_pi * v;
    const float x = (major + minor * std::cos(t)) * std::cos(a), z = (major + minor * std::cos(t)) * std::sin(a);
    const float y = minor * std::sin(t);
    return mq::Vec3{c.x + ct * x - st * y, c.y + st * x + ct * y, c.z + z};
  });
}

}  // namespace

mq::Mesh default_scene() {
  Builder b;
  b.grid(48, 48, [](float u, float v) { return mq::Vec3{-6.0f + 12.0f * u, 0.0f, -6.0f + 12.0f * v}; });
  sphere(b, {0.0f, 1.5f, 0.0f}, 1.5f, 128);
  sphere(b, {-3.2f, 0.9f, 1.6f}, 0.9f, 96);
  sphere(b, {2.6f, 0.6f, 2.4f}, 0.6f, 96);
  torus(b, {3.0f, 0.45f, -1.5f}, 1.1f, 0.45f, 0.0f, 144);
  torus(b, {-2.2f, 1.55f, -2.6f}, 1.2f, 0.35f, 1.2f, 144);
  return mq::Mesh::from_indexed(b.positions, b.indices);
}

}  // namespace mqcli
