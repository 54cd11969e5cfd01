// compute_prim_refs (four lanes per triangle, chunked in parallel) against the scalar definitions, reference by
// reference and bit for bit: boxes as std::min / std::max order them (signed zeros included), ids, which triangles
// are left out (NaN, inf, beyond max_coordinate), the gaps they leave closed in id order, and the bounds.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "build/executor.hpp"
#include "build/prim_refs.hpp"
#include "support/scenes.hpp"

using namespace mq;
using namespace mq::detail;

namespace {

struct ScalarRefs {
  std::vector<PrimRef> refs;
  BuildBox bounds, centroid_bounds;
};

ScalarRefs scalar_refs(const Mesh& mesh) {
  ScalarRefs out;
  for (std::size_t i = 0; i < mesh.triangle_count(); ++i) {
    const Triangle t = mesh.triangle(i);
    if (!is_buildable(t)) continue;
    PrimRef r;
    for (int k = 0; k < 3; ++k) {
      r.box.lo[k] = std::min(std::min(t.v0[k], t.v1[k]), t.v2[k]);
      r.box.hi[k] = std::max(std::max(t.v0[k], t.v1[k]), t.v2[k]);
    }
    r.box.hi[3] = 0.0f;
    r.set_id(static_cast<std::uint32_t>(i));
    out.refs.push_back(r);
    out.bounds.grow(r.box);
    const float c[4] = {r.centroid(0), r.centroid(1), r.centroid(2), 0.0f};
    out.centroid_bounds.grow_point(c);
  }
  return out;
}

void check_same(const Mesh& mesh) {
  const ScalarRefs want = scalar_refs(mesh);
  for (int threads : {1, 2}) {
    CAPTURE(threads);
    const PrimRefs got = with_threads(threads, [&] { return compute_prim_refs(mesh); });
    REQUIRE(got.refs.size() == want.refs.size());
    for (std::size_t i = 0; i < want.refs.size(); ++i) {
      CAPTURE(i);
      // lo with the id in lane 3, hi with lane 3 zero: all 32 bytes.
      REQUIRE(std::memcmp(&got.refs[i], &want.refs[i], sizeof(PrimRef)) == 0);
    }
    if (want.refs.empty()) continue;
    for (int k = 0; k < 3; ++k) {
      CHECK(got.bounds.lo[k] == want.bounds.lo[k]);
      CHECK(got.bounds.hi[k] == want.bounds.hi[k]);
      CHECK(got.centroid_bounds.lo[k] == want.centroid_bounds.lo[k]);
      CHECK(got.centroid_bounds.hi[k] == want.centroid_bounds.hi[k]);
    }
  }
}

}  // namespace

TEST_CASE("prim refs: equal the scalar definitions bit for bit") {
  check_same(Mesh{});
  check_same(test::random_soup(3, 1));
  check_same(test::random_soup(4, 20000, 1e3f, {1e5f, -3.0f, 0.0f}));  // three chunks
  check_same(test::sphere(40, 60));                                    // shared vertices, the last one used
  check_same(test::duplicates(500));
  check_same(test::slivers(2, 3000));
}

TEST_CASE("prim refs: signed zeros, unusable corners and the array's last vertex") {
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  const float big = std::nextafter(max_coordinate, inf);
  // Corners mixing +0 and -0 on every axis (std::min / std::max keep the first of equal values), then unusable
  // values in each corner and coordinate; the last vertex is (x, y, z) read with a 12-byte tail.
  std::vector<Vec3> p = {{0.0f, -0.0f, 0.0f}, {-0.0f, 0.0f, -0.0f}, {-0.0f, -0.0f, 0.0f}, {1.0f, 2.0f, 3.0f},
                         {nan, 0.0f, 0.0f},   {0.0f, inf, 0.0f},    {0.0f, 0.0f, -big},  {max_coordinate, -1.0f, 0.5f}};
  std::vector<std::uint32_t> idx;
  const std::uint32_t last = static_cast<std::uint32_t>(p.size() - 1);
  for (std::uint32_t a = 0; a < 3; ++a)
    for (std::uint32_t b = 0; b < 3; ++b)
      for (std::uint32_t c = 0; c < 3; ++c) idx.insert(idx.end(), {a, b, c});
  for (std::uint32_t bad = 4; bad <= 6; ++bad)
    for (int corner = 0; corner < 3; ++corner) {
      std::uint32_t t[3] = {0, 3, last};
      t[corner] = bad;
      idx.insert(idx.end(), t, t + 3);
    }
  idx.insert(idx.end(), {last, 3, 0});
  idx.insert(idx.end(), {3, last, last});
  const Mesh mesh = Mesh::from_indexed(p, idx);
  check_same(mesh);
  // Chunks with gaps: unusable triangles spread over a mesh of several chunks.
  std::vector<Vec3> q(mesh.positions().begin(), mesh.positions().end());
  std::vector<std::uint32_t> many;
  for (int rep = 0; rep < 900; ++rep) many.insert(many.end(), idx.begin(), idx.end());
  check_same(Mesh::from_indexed(q, many));
}
