#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "meshquery/meshquery.hpp"

TEST_CASE("mesh: indexed input is copied and validated") {
  std::vector<mq::Vec3> positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  std::vector<std::uint32_t> indices = {0, 1, 2, 0, 2, 3};
  mq::Mesh mesh = mq::Mesh::from_indexed(positions, indices);
  positions[0] = {9, 9, 9};  // the mesh owns a copy
  CHECK(mesh.triangle_count() == 2);
  CHECK(mesh.vertex_count() == 4);
  CHECK(mesh.triangle(1).v2 == mq::Vec3{0, 0, 1});
  CHECK(mesh.triangle(0).v0 == mq::Vec3{0, 0, 0});
}

TEST_CASE("mesh: an out-of-range index names the triangle") {
  std::vector<mq::Vec3> positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  std::vector<std::uint32_t> indices = {0, 1, 2, 0, 1, 3};
  try {
    (void)mq::Mesh::from_indexed(positions, indices);
    FAIL("expected an error");
  } catch (const mq::Error& e) {
    CHECK(std::string(e.what()).find("triangle 1") != std::string::npos);
  }
  std::vector<std::uint32_t> ragged = {0, 1};
  CHECK_THROWS_AS((void)mq::Mesh::from_indexed(positions, ragged), mq::Error);
}

TEST_CASE("mesh: soup and non-finite triangles") {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<mq::Vec3> corners = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {nan, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  mq::Mesh mesh = mq::Mesh::from_soup(corners);
  CHECK(mesh.triangle_count() == 2);
  CHECK(mesh.is_finite_triangle(0));
  CHECK_FALSE(mesh.is_finite_triangle(1));
  std::vector<mq::Vec3> bad(4);
  CHECK_THROWS_AS((void)mq::Mesh::from_soup(bad), mq::Error);
}

TEST_CASE("build options are validated") {
  mq::BuildOptions o;
  CHECK_NOTHROW(o.validate());
  o.width = 5;
  CHECK_THROWS_AS(o.validate(), mq::Error);
  o = {};
  o.bins = 33;
  CHECK_THROWS_AS(o.validate(), mq::Error);
  o = {};
  o.max_leaf_size = 0;
  CHECK_THROWS_AS(o.validate(), mq::Error);
  CHECK(mq::parse_structure("kdtree") == mq::Structure::kdtree);
  CHECK_THROWS_AS(mq::parse_structure("octree"), mq::Error);
  CHECK(mq::parse_kernel("packet16") == mq::Kernel::packet16);
}
