#include "query/winding_number.hpp"

#include <cmath>
#include <numbers>
#include <vector>

#include "build/executor.hpp"

namespace mq::detail {

double solid_angle(Vec3 p, const Triangle& t) {
  const double ax = double(t.v0.x) - p.x, ay = double(t.v0.y) - p.y, az = double(t.v0.z) - p.z;
  const double bx = double(t.v1.x) - p.x, by = double(t.v1.y) - p.y, bz = double(t.v1.z) - p.z;
  const double cx = double(t.v2.x) - p.x, cy = double(t.v2.y) - p.y, cz = double(t.v2.z) - p.z;
  const double la = std::sqrt(ax * ax + ay * ay + az * az);
  const double lb = std::sqrt(bx * bx + by * by + bz * bz);
  const double lc = std::sqrt(cx * cx + cy * cy + cz * cz);
  const double det = ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx);
  const double den = la * lb * lc + (ax * bx + ay * by + az * bz) * lc + (bx * cx + by * cy + bz * cz) * la +
                     (cx * ax + cy * ay + cz * az) * lb;
  return 2.0 * std::atan2(det, den);  // atan2(0, 0) = 0
}

double winding_number(const Mesh& mesh, Vec3 p) {
  constexpr std::size_t chunk = 4096;
  const std::size_t n = mesh.triangle_count();
  const std::size_t chunks = (n + chunk - 1) / chunk;
  std::vector<double> partial(chunks, 0.0);
  parallel_for(chunks, 1, [&](std::size_t begin, std::size_t end) {
    for (std::size_t c = begin; c < end; ++c) {
      double sum = 0.0;
      for (std::size_t i = c * chunk; i < std::min(n, (c + 1) * chunk); ++i)
        if (mesh.is_finite_triangle(i)) sum += solid_angle(p, mesh.triangle(i));
      partial[c] = sum;
    }
  });
  double total = 0.0;
  for (double s : partial) total += s;  // in chunk order: deterministic
  return total / (4.0 * std::numbers::pi);
}

}  // namespace mq::detail
