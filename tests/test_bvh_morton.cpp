// The Morton order of fast builds (build/morton_order.hpp) against plain references: codes by bit-by-bit
// interleaving, the sort (ascending, stable, a permutation), and the split index by a linear scan.
#include <doctest/doctest.h>

#include <algorithm>
#include <cstring>
#include <numeric>
#include <vector>

#include "build/morton_order.hpp"
#include "build/prim_refs.hpp"
#include "support/scenes.hpp"

using namespace mq;
using namespace mq::detail;

namespace {

/// Interleaves three 10-bit cells bit by bit: bit i of axis a -> bit 3i + a.
std::uint32_t reference_code(std::uint32_t x, std::uint32_t y, std::uint32_t z) {
  std::uint32_t c = 0;
  for (int i = 0; i < 10; ++i) {
    c |= ((x >> i) & 1u) << (3 * i);
    c |= ((y >> i) & 1u) << (3 * i + 1);
    c |= ((z >> i) & 1u) << (3 * i + 2);
  }
  return c;
}

}  // namespace

TEST_CASE("morton order: codes interleave the centroid's cells") {
  BuildBox cbox;
  const float lo[4] = {0, 0, 0, 0}, hi[4] = {1024, 1024, 1024, 0};
  cbox.grow_point(lo);
  cbox.grow_point(hi);
  test::Rng rng(5);
  for (int i = 0; i < 2000; ++i) {
    // Degenerate boxes at integer cell centres: the centroid's cell is exact.
    const std::uint32_t x = rng.below(1024), y = rng.below(1024), z = rng.below(1024);
    PrimRef r;
    r.box.lo[0] = r.box.hi[0] = float(x) + 0.5f;
    r.box.lo[1] = r.box.hi[1] = float(y) + 0.5f;
    r.box.lo[2] = r.box.hi[2] = float(z) + 0.5f;
    CHECK(morton_code(r, cbox) == reference_code(x, y, z));
  }
  // The far corner clamps to the last cell; a flat axis gives zeros.
  PrimRef corner;
  for (int a = 0; a < 3; ++a) corner.box.lo[a] = corner.box.hi[a] = 1024.0f;
  CHECK(morton_code(corner, cbox) == reference_code(1023, 1023, 1023));
  BuildBox flat;
  const float f0[4] = {0, 5, 0, 0}, f1[4] = {1024, 5, 1024, 0};
  flat.grow_point(f0);
  flat.grow_point(f1);
  PrimRef mid;
  mid.box.lo[0] = mid.box.hi[0] = 1.5f, mid.box.lo[1] = mid.box.hi[1] = 5.0f, mid.box.lo[2] = mid.box.hi[2] = 2.5f;
  CHECK(morton_code(mid, flat) == reference_code(1, 0, 2));
}

TEST_CASE("morton order: the sort is ascending, stable and a permutation; splits match a linear scan") {
  for (const Mesh& mesh : {test::random_soup(21, 5000), test::duplicates(700), test::sphere(40, 40)}) {
    PrimRefs p = compute_prim_refs(mesh);
    std::vector<PrimRef> before(p.refs.begin(), p.refs.end());
    const std::vector<std::uint32_t> codes = sort_by_morton(p.refs, p.centroid_bounds);
    REQUIRE(codes.size() == before.size());
    std::vector<std::uint32_t> ids;
    for (std::size_t i = 0; i < codes.size(); ++i) {
      CHECK(codes[i] == morton_code(p.refs[i], p.centroid_bounds));
      if (i > 0) {
        CHECK(codes[i - 1] <= codes[i]);
        if (codes[i - 1] == codes[i]) CHECK(p.refs[i - 1].id() < p.refs[i].id());  // stable: input in id order
      }
      ids.push_back(p.refs[i].id());
    }
    std::sort(ids.begin(), ids.end());
    std::vector<std::uint32_t> want(before.size());
    for (std::size_t i = 0; i < before.size(); ++i) want[i] = before[i].id();
    CHECK(ids == want);
    // Splits of many sub-ranges against a linear scan for the first code with the highest differing bit set.
    test::Rng rng(9);
    for (int k = 0; k < 500 && codes.size() >= 2; ++k) {
      std::size_t b = rng.below(codes.size() - 1), e = b + 2 + rng.below(std::min<std::size_t>(300, codes.size() - b - 1));
      e = std::min(e, codes.size());
      const std::size_t got = morton_split(codes.data(), b, e);
      const std::uint32_t diff = codes[b] ^ codes[e - 1];
      std::size_t want_mid = b + (e - b) / 2;
      if (diff != 0) {
        int bit = 31;
        while (!((diff >> bit) & 1u)) --bit;
        want_mid = b;
        while (!((codes[want_mid] >> bit) & 1u)) ++want_mid;
      }
      CHECK(got == want_mid);
      CHECK(got > b);
      CHECK(got < e);
    }
  }
}
