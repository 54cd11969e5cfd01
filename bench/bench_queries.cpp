#include "bench_queries.hpp"

#include <algorithm>
#include <cmath>
#include <random>

namespace mqb {
namespace {

mq::Vec3 normalize(mq::Vec3 v) { return v * (1.0f / mq::length(v)); }

float diagonal(const mq::Aabb& b) { return mq::length(b.extent()); }

mq::Vec3 uniform_in(const mq::Aabb& b, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  const mq::Vec3 e = b.extent();
  return {b.lo.x + u(rng) * e.x, b.lo.y + u(rng) * e.y, b.lo.z + u(rng) * e.z};
}

mq::Vec3 uniform_direction(std::mt19937& rng) {
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  const float z = 2.0f * u(rng) - 1.0f;
  const float phi = 2.0f * 3.14159265f * u(rng);
  const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
  return {r * std::cos(phi), r * std::sin(phi), z};
}

}  // namespace

std::vector<mq::Ray> camera_rays(const BenchMesh& mesh, int size) {
  const mq::Aabb b = mesh.bounds();
  const mq::Vec3 center = (b.lo + b.hi) * 0.5f;
  const float radius = 0.5f * diagonal(b);
  const mq::Vec3 view = normalize({-0.6f, -0.35f, -1.0f});
  const float fov = 0.8f;  // radians, vertical
  const mq::Vec3 eye = center - view * (radius / std::tan(fov / 2));
  const mq::Vec3 right = normalize(mq::cross(view, {0, 1, 0}));
  const mq::Vec3 up = mq::cross(right, view);
  const float half = std::tan(fov / 2);
  std::vector<mq::Ray> rays;
  rays.reserve(static_cast<std::size_t>(size) * size);
  for (int ty = 0; ty < size; ty += 4)
    for (int tx = 0; tx < size; tx += 4)
      for (int y = ty; y < ty + 4; ++y)
        for (int x = tx; x < tx + 4; ++x) {
          const float sx = (2.0f * (x + 0.5f) / size - 1.0f) * half;
          const float sy = (1.0f - 2.0f * (y + 0.5f) / size) * half;
          rays.push_back({eye, normalize(view + right * sx + up * sy), 0.0f, mq::inf});
        }
  return rays;
}

std::vector<mq::Ray> random_rays(const BenchMesh& mesh, std::size_t count, std::uint32_t seed) {
  std::mt19937 rng(seed);
  const mq::Aabb b = mesh.bounds();
  std::vector<mq::Ray> rays(count);
  for (mq::Ray& r : rays) r = {uniform_in(b, rng), uniform_direction(rng), 0.0f, mq::inf};
  return rays;
}

std::vector<mq::Ray> shadow_rays(const BenchMesh& mesh, std::size_t count, std::uint32_t seed) {
  std::mt19937 rng(seed);
  const mq::Aabb b = mesh.bounds();
  const mq::Vec3 e = b.extent();
  const mq::Vec3 light = {b.lo.x + 0.3f * e.x, b.hi.y + 1.5f * e.y, b.lo.z + 0.6f * e.z};
  const float lift = 1e-4f * diagonal(b);
  std::uniform_int_distribution<std::size_t> tri(0, mesh.triangle_count() - 1);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<mq::Ray> rays;
  rays.reserve(count);
  while (rays.size() < count) {
    const std::size_t t = tri(rng);
    const mq::Vec3 a = mesh.positions[mesh.indices[3 * t]], bb = mesh.positions[mesh.indices[3 * t + 1]],
                   c = mesh.positions[mesh.indices[3 * t + 2]];
    mq::Vec3 n = mq::cross(bb - a, c - a);
    if (!(mq::length(n) > 0.0f)) continue;
    float s = u(rng), r = u(rng);
    if (s + r > 1.0f) s = 1.0f - s, r = 1.0f - r;
    const mq::Vec3 p = a + (bb - a) * s + (c - a) * r;
    n = normalize(n);
    if (mq::dot(n, light - p) < 0.0f) n = -n;
    const mq::Vec3 o = p + n * lift;
    rays.push_back({o, light - o, 0.0f, 1.0f});
  }
  return rays;
}

std::vector<mq::Vec3> random_points(const BenchMesh& mesh, std::size_t count, std::uint32_t seed) {
  std::mt19937 rng(seed);
  mq::Aabb b = mesh.bounds();
  const mq::Vec3 pad = b.extent() * 0.1f;
  b = {b.lo - pad, b.hi + pad};
  std::vector<mq::Vec3> pts(count);
  for (mq::Vec3& p : pts) p = uniform_in(b, rng);
  return pts;
}

}  // namespace mqb
