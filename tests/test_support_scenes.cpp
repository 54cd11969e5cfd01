#include <doctest/doctest.h>

#include <map>

#include "support/scenes.hpp"

using namespace mq;

TEST_CASE("support: generators are deterministic and well-formed") {
  const Mesh a = test::random_soup(42, 100), b = test::random_soup(42, 100);
  REQUIRE(a.triangle_count() == 100);
  for (std::size_t i = 0; i < a.triangle_count(); ++i) CHECK(a.triangle(i).v1 == b.triangle(i).v1);

  const Mesh s = test::sphere(8, 16);
  CHECK(s.triangle_count() == 2 * 16 * (8 - 1));
  // Closed: every undirected edge is used by exactly two triangles.
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
  for (std::size_t t = 0; t < s.triangle_count(); ++t)
    for (int k = 0; k < 3; ++k) {
      std::uint32_t u = s.indices()[3 * t + k], v = s.indices()[3 * t + (k + 1) % 3];
      edges[{std::min(u, v), std::max(u, v)}]++;
    }
  for (const auto& [e, count] : edges) CHECK(count == 2);

  CHECK(test::grid(3, 2).triangle_count() == 12);
  CHECK(test::subdivide(test::grid(1, 1), 2).triangle_count() == 32);
  CHECK(test::standard_meshes().size() >= 20);
  CHECK(test::camera_rays(test::bounds(s), 8, 4).size() == 32);
}
