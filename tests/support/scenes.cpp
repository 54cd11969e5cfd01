#include "support/scenes.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace mq::test {

std::uint64_t Rng::next_u64() {
  // splitmix64 (Steele, Lea, Flood 2014): small, fast, good enough for test data.
  std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double Rng::uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }

Vec3 Rng::point_in(const Aabb& box) {
  return {uniform(box.lo.x, box.hi.x), uniform(box.lo.y, box.hi.y), uniform(box.lo.z, box.hi.z)};
}

Vec3 Rng::direction() {
  // Uniform on the sphere: z uniform in [-1, 1], azimuth uniform.
  const double z = 2.0 * uniform() - 1.0;
  const double phi = 2.0 * 3.14159265358979323846 * uniform();
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  return {static_cast<float>(r * std::cos(phi)), static_cast<float>(r * std::sin(phi)), static_cast<float>(z)};
}

Mesh random_soup(std::uint64_t seed, std::size_t n, float scale, Vec3 offset, float size) {
  Rng rng(seed);
  std::vector<Vec3> corners;
  corners.reserve(3 * n);
  const Aabb box{offset, offset + Vec3{scale, scale, scale}};
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 c = rng.point_in(box);
    for (int k = 0; k < 3; ++k) {
      const Vec3 d{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)};
      corners.push_back(c + d * (0.5f * size * scale));
    }
  }
  return Mesh::from_soup(corners);
}

Mesh sphere(int rings, int segments, float radius, Vec3 center, float perturb, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<Vec3> positions;
  std::vector<std::uint32_t> indices;
  const double pi = 3.14159265358979323846;
  auto push = [&](double theta, double phi) {
    const double r = radius * (1.0 + perturb * (2.0 * rng.uniform() - 1.0));
    positions.push_back({static_cast<float>(center.x + r * std::sin(theta) * std::cos(phi)),
                         static_cast<float>(center.y + r * std::sin(theta) * std::sin(phi)),
                         static_cast<float>(center.z + r * std::cos(theta))});
  };
  push(0.0, 0.0);  // north pole: vertex 0
  for (int i = 1; i < rings; ++i)
    for (int j = 0; j < segments; ++j) push(pi * i / rings, 2.0 * pi * j / segments);
  push(pi, 0.0);  // south pole: last vertex
  const auto ring_vertex = [&](int i, int j) {
    return static_cast<std::uint32_t>(1 + (i - 1) * segments + (j % segments));
  };
  const auto south = static_cast<std::uint32_t>(positions.size() - 1);
  for (int j = 0; j < segments; ++j) indices.insert(indices.end(), {0u, ring_vertex(1, j), ring_vertex(1, j + 1)});
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      const std::uint32_t a = ring_vertex(i, j), b = ring_vertex(i + 1, j), c = ring_vertex(i + 1, j + 1),
                          d = ring_vertex(i, j + 1);
      indices.insert(indices.end(), {a, b, c, a, c, d});
    }
  for (int j = 0; j < segments; ++j)
    indices.insert(indices.end(), {ring_vertex(rings - 1, j), south, ring_vertex(rings - 1, j + 1)});
  return Mesh::from_indexed(positions, indices);
}

Mesh grid(int nx, int ny, float scale, Vec3 offset) {
  std::vector<Vec3> positions;
  std::vector<std::uint32_t> indices;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i)
      positions.push_back(offset + Vec3{scale * static_cast<float>(i) / nx, scale * static_cast<float>(j) / ny, 0});
  const auto at = [&](int i, int j) { return static_cast<std::uint32_t>(j * (nx + 1) + i); };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      indices.insert(indices.end(),
                     {at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j), at(i + 1, j + 1), at(i, j + 1)});
  return Mesh::from_indexed(positions, indices);
}

Mesh duplicates(std::size_t n) {
  std::vector<Vec3> corners;
  corners.reserve(3 * n);
  for (std::size_t i = 0; i < n; ++i)
    corners.insert(corners.end(), {{0.1f, 0.2f, 0.3f}, {0.9f, 0.1f, 0.4f}, {0.5f, 0.8f, 0.6f}});
  return Mesh::from_soup(corners);
}

Mesh slivers(std::uint64_t seed, std::size_t n) {
  Rng rng(seed);
  std::vector<Vec3> corners;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 a = rng.point_in({{0, 0, 0}, {1, 1, 1}});
    const Vec3 b = a + rng.direction() * 0.3f;
    Vec3 c = a + (b - a) * rng.uniform(0, 1);
    if (i % 3 != 0) c = c + rng.direction() * 1e-5f;  // every third sliver stays exactly collinear (zero area)
    corners.insert(corners.end(), {a, b, c});
  }
  return Mesh::from_soup(corners);
}

Mesh subdivide(const Mesh& mesh, int levels) {
  std::vector<Vec3> corners;
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    const Triangle tri = mesh.triangle(t);
    corners.insert(corners.end(), {tri.v0, tri.v1, tri.v2});
  }
  for (int l = 0; l < levels; ++l) {
    std::vector<Vec3> next;
    next.reserve(corners.size() * 4);
    for (std::size_t i = 0; i < corners.size(); i += 3) {
      const Vec3 a = corners[i], b = corners[i + 1], c = corners[i + 2];
      const Vec3 ab = (a + b) * 0.5f, bc = (b + c) * 0.5f, ca = (c + a) * 0.5f;
      next.insert(next.end(), {a, ab, ca, ab, b, bc, ca, bc, c, ab, bc, ca});
    }
    corners.swap(next);
  }
  return Mesh::from_soup(corners);
}

Aabb bounds(const Mesh& mesh) {
  Aabb box;
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    if (!mesh.is_finite_triangle(t)) continue;
    const Triangle tri = mesh.triangle(t);
    box.grow(tri.v0);
    box.grow(tri.v1);
    box.grow(tri.v2);
  }
  return box;
}

namespace {
Aabb grown(const Aabb& box, float fraction) {
  if (box.is_empty()) return {{-1, -1, -1}, {1, 1, 1}};
  const Vec3 e = box.extent() * fraction;
  return {box.lo - e, box.hi + e};
}
}  // namespace

std::vector<Ray> random_rays(std::uint64_t seed, std::size_t n, const Aabb& box) {
  Rng rng(seed);
  const Aabb b = grown(box, 0.1f);
  std::vector<Ray> rays(n);
  for (Ray& r : rays) r = Ray{rng.point_in(b), rng.direction(), 0.0f, inf};
  return rays;
}

std::vector<Ray> camera_rays(const Aabb& box_in, int width, int height) {
  const Aabb box = grown(box_in, 0.0f);
  const Vec3 centre = (box.lo + box.hi) * 0.5f;
  const float radius = std::max(0.5f * length(box.extent()), 1e-30f);
  const Vec3 view = Vec3{0.3f, 0.4f, 1.0f} * (1.0f / length(Vec3{0.3f, 0.4f, 1.0f}));
  const Vec3 eye = centre + view * (2.2f * radius);
  const Vec3 forward = -view;
  Vec3 right = cross(forward, Vec3{0, 1, 0});
  right = right * (1.0f / length(right));
  const Vec3 up = cross(right, forward);
  std::vector<Ray> rays;
  rays.reserve(static_cast<std::size_t>(width) * height);
  const float tan_half = 0.5f;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const float sx = (2.0f * (x + 0.5f) / width - 1.0f) * tan_half * width / height;
      const float sy = (1.0f - 2.0f * (y + 0.5f) / height) * tan_half;
      rays.push_back(Ray{eye, forward + right * sx + up * sy, 0.0f, inf});
    }
  return rays;
}

std::vector<Vec3> random_points(std::uint64_t seed, std::size_t n, const Aabb& box, float margin) {
  Rng rng(seed);
  const Aabb b = grown(box, margin);
  std::vector<Vec3> points(n);
  for (Vec3& p : points) p = rng.point_in(b);
  return points;
}

std::vector<NamedMesh> standard_meshes(bool large) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<NamedMesh> out;
  out.push_back({"empty", Mesh{}});
  out.push_back({"one triangle", Mesh::from_soup(std::vector<Vec3>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}})});
  out.push_back({"three triangles", random_soup(3, 3)});
  out.push_back({"seven triangles", random_soup(7, 7)});
  for (std::uint64_t s = 0; s < 6; ++s)
    out.push_back({"soup " + std::to_string(s), random_soup(100 + s, 50 + 300 * s)});
  out.push_back({"soup big triangles", random_soup(200, 400, 1.0f, {}, 0.8f)});
  out.push_back({"soup scale 1e-3", random_soup(201, 500, 1e-3f)});
  out.push_back({"soup scale 1e3", random_soup(202, 500, 1e3f)});
  out.push_back({"soup scale 1e6", random_soup(203, 500, 1e6f)});
  out.push_back({"soup offset 1e5", random_soup(204, 500, 1.0f, {1e5f, -1e5f, 1e5f})});
  out.push_back({"sphere", sphere(24, 48, 1.0f)});
  out.push_back({"perturbed sphere offset 1e5", sphere(16, 32, 10.0f, {1e5f, 2e4f, -1e5f}, 0.05f, 7)});
  out.push_back({"coplanar grid", grid(30, 30)});
  out.push_back({"identical centroids", duplicates(large ? 100000 : 2000)});
  out.push_back({"slivers", slivers(5, 400)});
  {
    Mesh soup = random_soup(300, 200);
    std::vector<Vec3> corners(soup.positions().begin(), soup.positions().end());
    for (std::size_t i = 0; i < corners.size(); i += 37) corners[i].y = nan;
    corners[4].x = inf;
    corners[10].z = -inf;
    out.push_back({"soup with nan/inf vertices", Mesh::from_soup(corners)});
  }
  {
    Mesh soup = random_soup(301, 100);
    std::vector<Vec3> corners(soup.positions().begin(), soup.positions().end());
    corners[0] = {1e30f, 1e30f, 1e30f};
    out.push_back({"soup with a 1e30 vertex", Mesh::from_soup(corners)});
  }
  if (large) {
    out.push_back({"soup 100k", random_soup(400, 100000, 1.0f, {}, 0.02f)});
    out.push_back({"sphere 100k", sphere(224, 224, 1.0f, {}, 0.01f, 3)});
  }
  return out;
}

}  // namespace mq::test
