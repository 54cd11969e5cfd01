#pragma once
// Many horizontal reductions at once: W vectors of W lanes reduced by one tree of shuffles and maxima that
// transposes as it goes, ending with the W results in one vector (for the packet frustum, query/packet_frustum.hpp,
// which reduces 19 vectors per packet).
#include "simd/vfloat.hpp"

// GCC 12 bug 105593 (see vfloat.hpp): the 16-lane shuffles and maxima inlined here trip -W(maybe-)uninitialized.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif

namespace mq::detail::simd {

namespace reduce_detail {
// The levels of reduce_max_many's tree: the max of two shuffles of (a, b), halving the lanes each input's partial
// maxima occupy. W = 16 starts with 256-bit halves (level 1), W = 8 with 128-bit ones (level 2); levels 3 and 4
// work within 128-bit lanes.
template <int Level>
inline __m256 level8(__m256 a, __m256 b) {
  if constexpr (Level == 2) return _mm256_max_ps(_mm256_permute2f128_ps(a, b, 0x20), _mm256_permute2f128_ps(a, b, 0x31));
  if constexpr (Level == 3)
    return _mm256_max_ps(_mm256_shuffle_ps(a, b, _MM_SHUFFLE(1, 0, 1, 0)), _mm256_shuffle_ps(a, b, _MM_SHUFFLE(3, 2, 3, 2)));
  if constexpr (Level == 4)
    return _mm256_max_ps(_mm256_shuffle_ps(a, b, _MM_SHUFFLE(2, 0, 2, 0)), _mm256_shuffle_ps(a, b, _MM_SHUFFLE(3, 1, 3, 1)));
}
#if defined(__AVX512F__)
template <int Level>
inline __m512 level16(__m512 a, __m512 b) {
  if constexpr (Level == 1) return _mm512_max_ps(_mm512_shuffle_f32x4(a, b, 0x44), _mm512_shuffle_f32x4(a, b, 0xEE));
  if constexpr (Level == 2)
    return _mm512_max_ps(_mm512_shuffle_f32x4(a, b, _MM_SHUFFLE(2, 0, 2, 0)),
                         _mm512_shuffle_f32x4(a, b, _MM_SHUFFLE(3, 1, 3, 1)));
  if constexpr (Level == 3)
    return _mm512_max_ps(_mm512_shuffle_ps(a, b, _MM_SHUFFLE(1, 0, 1, 0)), _mm512_shuffle_ps(a, b, _MM_SHUFFLE(3, 2, 3, 2)));
  if constexpr (Level == 4)
    return _mm512_max_ps(_mm512_shuffle_ps(a, b, _MM_SHUFFLE(2, 0, 2, 0)), _mm512_shuffle_ps(a, b, _MM_SHUFFLE(3, 1, 3, 1)));
}
#endif
}  // namespace reduce_detail

/// out[i] = reduce_max(v[i]) for W vectors v of W = 8 or 16 NaN-free lanes, all at once: a tree of shuffles and
/// maxima that transposes as it reduces (W - 1 steps of three operations, instead of 2 log2(W) operations per
/// vector), ending in one store.
template <int W>
inline void reduce_max_many(const vfloat<W>* v, float* out) {
  using namespace reduce_detail;
  static_assert(W == 8 || W == 16);
  if constexpr (W == 16) {
#if defined(__AVX512F__)
    // The tree leaves input i at lane 4 (i mod 4) + (i / 4): feed it v of that lane, so that lane q ends with v[q].
    __m512 b[8], c[4], d[2];
    for (int i = 0; i < 8; ++i) b[i] = level16<1>(v[4 * ((2 * i) % 4) + (2 * i) / 4], v[4 * ((2 * i + 1) % 4) + (2 * i + 1) / 4]);
    for (int i = 0; i < 4; ++i) c[i] = level16<2>(b[2 * i], b[2 * i + 1]);
    for (int i = 0; i < 2; ++i) d[i] = level16<3>(c[2 * i], c[2 * i + 1]);
    _mm512_storeu_ps(out, level16<4>(d[0], d[1]));
#endif
  } else {
    // The tree leaves input i at lane 4 (i mod 2) + i / 2.
    __m256 c[4], d[2];
    for (int i = 0; i < 4; ++i) c[i] = level8<2>(v[4 * ((2 * i) % 2) + (2 * i) / 2], v[4 * ((2 * i + 1) % 2) + (2 * i + 1) / 2]);
    for (int i = 0; i < 2; ++i) d[i] = level8<3>(c[2 * i], c[2 * i + 1]);
    _mm256_storeu_ps(out, level8<4>(d[0], d[1]));
  }
}

}  // namespace mq::detail::simd

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
