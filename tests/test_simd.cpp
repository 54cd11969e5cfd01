// The SIMD layer (engine/src/simd/): loads, fused ops, masks and reductions against plain loops.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <limits>

#include "simd/reduce_many.hpp"
#include "simd/vfloat.hpp"

namespace {

template <int N>
struct Lanes {
  static constexpr int W = N;
};

template <int W>
void check_lanes() {
  using namespace mq::detail::simd;
  alignas(64) float a[W], b[W], c[W], out[W];
  for (int i = 0; i < W; ++i) {
    a[i] = 1.0f + 0.37f * static_cast<float>(i) - (i % 3 == 0 ? 5.0f : 0.0f);
    b[i] = 3.0f - 0.11f * static_cast<float>(i * i);
    c[i] = 1e-3f * static_cast<float>(i) - 0.25f;
  }
  const vfloat<W> va = load<W>(a), vb = load<W>(b), vc = load<W>(c);

  store<W>(out, fmadd<W>(va, vb, vc));
  for (int i = 0; i < W; ++i) CHECK(out[i] == std::fma(a[i], b[i], c[i]));
  store<W>(out, fmsub<W>(va, vb, vc));
  for (int i = 0; i < W; ++i) CHECK(out[i] == std::fma(a[i], b[i], -c[i]));
  // Unfused products round like scalar code (-ffp-contract=off).
  store<W>(out, va * vb - vc * va);
  for (int i = 0; i < W; ++i) {
    volatile float p = a[i] * b[i], q = c[i] * a[i];
    CHECK(out[i] == p - q);
  }

  const std::uint32_t bits = movemask<W>(va < vb);
  std::uint32_t expect = 0;
  for (int i = 0; i < W; ++i) expect |= (a[i] < b[i] ? 1u : 0u) << i;
  CHECK(bits == expect);
  std::uint32_t signs = 0;
  for (int i = 0; i < W; ++i) signs |= (std::signbit(a[i]) ? 1u : 0u) << i;
  CHECK(sign_bits<W>(va) == signs);
  CHECK(sign_bits<W>(vfloat<W>(-0.0f)) == (1u << W) - 1);
  for (std::uint32_t m : {0u, 1u, 0x5u, (1u << W) - 1, 1u << (W - 1)}) CHECK(movemask<W>(mask_from_bits<W>(m)) == m);

  int visited = 0;
  for (std::uint32_t m = expect; m; m = clear_first(m)) {
    CHECK(((expect >> first_bit(m)) & 1u) == 1u);
    ++visited;
  }
  CHECK(visited == popcount(expect));

  float mn = a[0], mx = a[0];
  for (int i = 1; i < W; ++i) mn = std::min(mn, a[i]), mx = std::max(mx, a[i]);
  CHECK(reduce_min<W>(va) == mn);
  CHECK(reduce_max<W>(va) == mx);
  CHECK(lane<W>(va, W - 1) == a[W - 1]);

  store<W>(out, select<W>(va < vb, va, vb));
  for (int i = 0; i < W; ++i) CHECK(out[i] == (a[i] < b[i] ? a[i] : b[i]));

  // NaN never wins the accumulating min/max.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  store<W>(out, max_or_acc<W>(vfloat<W>(nan), va));
  for (int i = 0; i < W; ++i) CHECK(out[i] == a[i]);
  store<W>(out, min_or_acc<W>(vfloat<W>(nan), vb));
  for (int i = 0; i < W; ++i) CHECK(out[i] == b[i]);

  alignas(64) std::uint32_t ids[W];
  for (int i = 0; i < W; ++i) ids[i] = i == 1 ? 0xFFFFFFFFu : static_cast<std::uint32_t>(i * 7);
  const auto valid = as_fmask<W>(load_int<W>(ids) != vint<W>(-1));
  CHECK(movemask<W>(valid) == (((1u << W) - 1) & ~2u));
}

}  // namespace

TEST_CASE("simd layer: 8x8 transpose") {
  float in[64 + 1];
  for (int i = 0; i < 65; ++i) in[i] = static_cast<float>(i);
  alignas(64) float out[8][16];
  mq::detail::simd::transpose_8x8(in + 1, &out[0][0] + 8, 16);  // unaligned input
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j) CHECK(out[j][8 + i] == in[1 + 8 * i + j]);

  // The in-register form, and (AVX-512) two halves joined into 16 lanes.
  mq::detail::simd::vfloat<8> t[8], u[8];
  mq::detail::simd::transpose_8x8(in + 1, t);
  for (int j = 0; j < 8; ++j)
    for (int i = 0; i < 8; ++i) CHECK(mq::detail::simd::lane<8>(t[j], i) == in[1 + 8 * i + j]);
#if defined(__AVX512F__)
  mq::detail::simd::transpose_8x8(in, u);
  for (int j = 0; j < 8; ++j) {
    const mq::detail::simd::vfloat<16> c = mq::detail::simd::concat(t[j], u[j]);
    for (int i = 0; i < 8; ++i) {
      CHECK(mq::detail::simd::lane<16>(c, i) == in[1 + 8 * i + j]);
      CHECK(mq::detail::simd::lane<16>(c, 8 + i) == in[8 * i + j]);
    }
  }
#else
  (void)u;
#endif
}

namespace {
// reduce_max_many: W vectors whose maxima sit in every lane position (and include infinities and signed zeros).
template <int W>
void check_reduce_many() {
  using namespace mq::detail::simd;
  alignas(64) float in[W][W];
  for (int round = 0; round < W; ++round) {
    for (int k = 0; k < W; ++k)
      for (int i = 0; i < W; ++i) in[k][i] = static_cast<float>((k * 7 + i * 13 + round * 5) % 31) - 15.0f - 0.5f * k;
    for (int k = 0; k < W; ++k) in[k][(k + round) % W] = 100.0f + static_cast<float>(k);
    in[1][round] = std::numeric_limits<float>::infinity();
    for (int i = 0; i < W; ++i) in[2][i] = -std::numeric_limits<float>::infinity();
    vfloat<W> v[W];
    for (int k = 0; k < W; ++k) v[k] = load<W>(in[k]);
    float out[W];
    reduce_max_many<W>(v, out);
    for (int k = 0; k < W; ++k) CHECK(out[k] == reduce_max<W>(v[k]));
  }
}
}  // namespace

TEST_CASE("simd layer: many reductions at once") {
  check_reduce_many<8>();
#if defined(__AVX512F__)
  check_reduce_many<16>();
#endif
}

TEST_CASE_TEMPLATE("simd layer matches scalar loops", L, Lanes<4>, Lanes<8>) { check_lanes<L::W>(); }

#if defined(__AVX512F__)
TEST_CASE("simd layer: 16 lanes (AVX-512)") { check_lanes<16>(); }
#endif
