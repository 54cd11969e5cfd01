// Hostile and degenerate inputs, each a named case with its expected behaviour, for every structure.
#include <doctest/doctest.h>

#include <sys/mman.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "io/tree_format.hpp"
#include "support/scenes.hpp"
#include "support/structures.hpp"

using namespace mq;

namespace {
const float qnan = std::numeric_limits<float>::quiet_NaN();

// One good triangle in the z = 0 plane plus poisoned ones around it.
Mesh poisoned_mesh() {
  std::vector<Vec3> corners = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};                    // prim 0: good
  const Vec3 bad[] = {{qnan, 0, 0}, {inf, 0, 0}, {0, -inf, 0}, {1e30f, 1e30f, 1e30f}};
  for (const Vec3& b : bad) corners.insert(corners.end(), {b, {5, 5, 5}, {6, 5, 5}});  // prims 1..4
  corners.insert(corners.end(), {{0, 0, 2}, {1, 0, 2}, {0, 1, 2}});                  // prim 5: good, above
  return Mesh::from_soup(corners);
}
}  // namespace

TEST_CASE("hostile: NaN, inf and 1e30 vertices are skipped without poisoning bounds") {
  const Mesh mesh = poisoned_mesh();
  for (const auto& config : test::all_structures()) {
    CAPTURE(config.name);
    const Scene scene = Scene::build(mesh, config.options);
    const Hit up = scene.intersect(Ray{{0.2f, 0.2f, -1}, {0, 0, 1}});
    CHECK(up.prim == 0);
    CHECK(up.t == doctest::Approx(1.0f));
    const Hit down = scene.intersect(Ray{{0.2f, 0.2f, 3}, {0, 0, -1}});
    CHECK(down.prim == 5);
    CHECK(scene.occluded(Ray{{0.2f, 0.2f, -1}, {0, 0, 1}}));
    const ClosestPoint cp = scene.closest_point({0.25f, 0.25f, 0.5f});
    CHECK(cp.prim == 0);
    CHECK(cp.distance == doctest::Approx(0.5f));
    CHECK(std::isfinite(cp.point.x));
    // The poisoned triangles' finite corners (5,5,5)-(6,5,5) are not hit: their triangles are not finite.
    CHECK_FALSE(scene.intersect(Ray{{5.5f, 5, 4}, {0, 0, 1}}).is_hit());
  }
}

TEST_CASE("hostile: NaN and inf rays, zero directions and empty intervals miss") {
  const Mesh mesh = test::sphere(12, 24);
  const Ray bad_rays[] = {
      {{qnan, 0, 0}, {1, 0, 0}},      {{0, 0, 0}, {qnan, 0, 0}},         {{inf, 0, 0}, {-1, 0, 0}},
      {{0, 0, 0}, {inf, 1, 0}},      {{0, 0, 0}, {0, 0, 0}},           {{0, 0, 0}, {1, 0, 0}, 2.0f, 1.0f},
      {{0, 0, 0}, {1, 0, 0}, qnan},   {{0, 0, 0}, {1, 0, 0}, 0.0f, qnan}, {{0, 0, 0}, {1, 0, 0}, -inf, -inf},
  };
  for (const auto& config : test::all_structures()) {
    CAPTURE(config.name);
    const Scene scene = Scene::build(mesh, config.options);
    for (const Ray& r : bad_rays) {
      const Hit h = scene.intersect(r);
      CHECK_FALSE(h.is_hit());
      CHECK(h.t == inf);
      CHECK_FALSE(scene.occluded(r));
    }
    CHECK(scene.intersect(Ray{{0, 0, 0}, {1, 0, 0}}).is_hit());  // the same scene with a sane ray does hit
  }
}

TEST_CASE("hostile: closest point with NaN/inf query points or a negative radius finds nothing") {
  const Mesh mesh = test::sphere(12, 24);
  for (const auto& config : test::all_structures()) {
    CAPTURE(config.name);
    const Scene scene = Scene::build(mesh, config.options);
    CHECK_FALSE(scene.closest_point({qnan, 0, 0}).is_found());
    CHECK_FALSE(scene.closest_point({0, inf, 0}).is_found());
    CHECK_FALSE(scene.closest_point({0, 0, 0}, -1.0f).is_found());
    CHECK_FALSE(scene.closest_point({0, 0, 0}, qnan).is_found());
    CHECK(scene.closest_point({0, 0, 0}).is_found());
  }
}

TEST_CASE("hostile: more than 2^32-1 triangles are rejected, not wrapped") {
  // A 48 GiB read-only, never-touched anonymous mapping stands in for the index array: the count is checked before
  // any index is read, so no page is ever faulted in.
  const std::size_t count = 3ull * (1ull << 32);
  void* p = mmap(nullptr, count * sizeof(std::uint32_t), PROT_READ, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
  REQUIRE(p != MAP_FAILED);
  const std::vector<Vec3> positions(3);
  const std::span<const std::uint32_t> indices(static_cast<const std::uint32_t*>(p), count);
  CHECK_THROWS_WITH_AS((void)Mesh::borrow(nullptr, positions, indices), doctest::Contains("2^32-1"), Error);
  munmap(p, count * sizeof(std::uint32_t));
}

TEST_CASE("hostile: tree-file section counts larger than the file are rejected before allocating") {
  // Each section's count set to 2^40 .. 2^64-1 elements (terabytes, or a byte size that overflows 64 bits), with
  // the header checksum made valid again: an allocation sized by such a count would throw std::bad_alloc (or take
  // the machine down) instead of the loader's mq::Error.
  namespace tf = mq::detail::tree_file;
  for (const auto& config : test::all_structures()) {
    if (config.options.structure != Structure::bvh && config.options.structure != Structure::kdtree) continue;
    CAPTURE(config.name);
    const std::vector<std::byte> good = serialize_scene(Scene::build(test::random_soup(3, 200), config.options));
    tf::FileHeader header;
    REQUIRE(good.size() > sizeof(header));
    std::memcpy(&header, good.data(), sizeof(header));
    for (std::uint32_t i = 0; i < header.section_count && i < tf::max_sections; ++i)
      for (std::uint64_t count : {std::uint64_t(1) << 40, std::uint64_t(1) << 58, ~std::uint64_t(0) / 3, ~std::uint64_t(0)}) {
        CAPTURE(i);
        CAPTURE(count);
        tf::FileHeader h = header;
        h.sections[i].count = count;
        h.header_checksum = 0;
        h.header_checksum = tf::checksum(&h, sizeof(h));
        std::vector<std::byte> bytes = good;
        std::memcpy(bytes.data(), &h, sizeof(h));
        CHECK_THROWS_AS((void)load_scene_from_memory(bytes, "huge_count.tree"), Error);
      }
  }
}
