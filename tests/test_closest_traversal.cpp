// The building blocks of the closest-point traversal: the branch-free near-to-far child order and the slot stack
// it writes into (including its move from inline storage to the heap, which real trees rarely reach).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <vector>

#include "query/closest_stack.hpp"
#include "simd/point_box_order.hpp"
#include "support/scenes.hpp"

namespace {

using namespace mq::detail;

template <int N>
struct Width {
  static constexpr int value = N;
};

}  // namespace

TEST_CASE_TEMPLATE("closest traversal: near_far_slots orders hit lanes far to near", T, Width<4>, Width<8>) {
  constexpr int W = T::value;
  mq::test::Rng rng(42);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float pool[] = {0.0f, -0.0f, 1.0f, 1.0f, 2.5f, 1e-30f, 3e38f, mq::inf, nan, 7.0f};
  for (int trial = 0; trial < 4000; ++trial) {
    alignas(64) float d[W];
    for (float& x : d) x = trial % 2 ? pool[rng.below(10)] : float(rng.below(1000)) * 0.25f;
    std::uint32_t bits = std::uint32_t(rng.below(1u << W));
    if (bits == 0) bits = 1;
    const int n = simd::popcount(bits);
    alignas(64) std::int32_t slot[W];
    near_far_slots<W>(simd::load<W>(d), simd::mask_from_bits<W>(bits), n, slot);
    // Every hit lane gets a distinct slot in 0..n-1, the others the scratch slot W.
    std::vector<int> owner(W + 1, -1);
    for (int i = 0; i < W; ++i) {
      CAPTURE(i);
      if (!((bits >> i) & 1u)) {
        CHECK(slot[i] == W);
        continue;
      }
      REQUIRE(slot[i] >= 0);
      REQUIRE(slot[i] < n);
      CHECK(owner[slot[i]] == -1);
      owner[slot[i]] = i;
    }
    // Slot n-1 (popped first) is the nearest; non-NaN distances never increase from slot n-1 down to 0.
    for (int s = n - 1; s > 0; --s) {
      const float near = d[owner[s]], far = d[owner[s - 1]];
      if (!std::isnan(near) && !std::isnan(far)) CHECK(std::fabs(near) <= std::fabs(far));
    }
  }
}

TEST_CASE("closest traversal: SlotStack keeps its entries when it moves to the heap") {
  SlotStack<int, 8, 5> stack;
  int next = 0;
  std::vector<int> want;
  for (int round = 0; round < 100; ++round) {
    int* top = stack.slots();
    const int keep = round % 5;
    for (int k = 0; k < 5; ++k) top[k] = next + k;  // all Room slots may be written
    for (int k = 0; k < keep; ++k) want.push_back(next + k);
    stack.advance(std::size_t(keep));
    next += 5;
    if (round % 7 == 6) {
      CHECK(stack.pop() == want.back());
      want.pop_back();
    }
  }
  while (!want.empty()) {
    REQUIRE_FALSE(stack.empty());
    CHECK(stack.pop() == want.back());
    want.pop_back();
  }
  CHECK(stack.empty());
}
