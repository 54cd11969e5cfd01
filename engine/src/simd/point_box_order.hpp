#pragma once
// Near-to-far order of the hit children of a wide node without data-dependent branches: the closest-point
// traversal's replacement for an insertion sort, whose compare-and-shift branches mispredicted on about a third of
// all inner nodes (callgrind --branch-sim: 47 mispredicts per query on armadillo, of 156). Each hit child gets its
// rank by distance from W broadcast compares, and the rank gives its stack slot directly, in the spirit of the
// rank-and-scatter child ordering of wide-BVH traversers (tinybvh BVH8_CPU, Embree's sorting networks).
#include <bit>
#include <cstdint>

#include "simd/vfloat.hpp"

namespace mq::detail {

/// Unique keys that order like the distances: the float bits (non-negative floats order as integers; the sign bit
/// is cleared so -0 and negative NaNs cannot sort first) with the lane index in the 4 lowest mantissa bits, capped
/// below +inf so that every hit lane's key is a finite float's bits (nearest_lane reduces them as floats). Culled
/// lanes get +inf, above every hit lane's key, so no hit lane ever counts them.
template <int W>
inline simd::vint<W> order_keys(const simd::vfloat<W>& d2, const simd::vmask<W>& hit) {
  using VI = simd::vint<W>;
  const simd::vimask<W> ihit(xsimd::bool_cast(hit));
  const VI lane = simd::lane_index<W>();
  const VI key = xsimd::min((simd::as_int<W>(d2) & VI(0x7FFFFFF0)) | lane, VI(0x7F7FFFF0) | lane);
  return simd::select<W>(ihit, key, VI(0x7F800000));
}

/// Stack slots for the children of one node, far to near. `d2` holds the W child distances (any values, NaN
/// included), `hit` the children to keep (n = popcount of its bits, n >= 1). Writes slot[i] = n - 1 - rank(i) for
/// hit lanes, where rank orders the hit lanes by distance (ties by lane index), and slot[i] = W for the others:
/// slots 0..n-1 receive each hit child exactly once, the nearest in slot n - 1.
template <int W>
inline void near_far_slots(const simd::vfloat<W>& d2, const simd::vmask<W>& hit, int n, std::int32_t (&slot)[W]) {
  static_assert(W <= 16);
  using VI = simd::vint<W>;
  const VI key = order_keys<W>(d2, hit);
  alignas(64) std::int32_t k[W];
  key.store_aligned(k);
  VI rank(0);
  for (int j = 0; j < W; ++j) {
    if constexpr (W <= 8) {
      // SSE/AVX2 compare masks are vectors with -1 in true lanes: subtracting one counts it (1 op, not 2).
      rank = rank - VI(typename VI::register_type(VI(k[j]) < key));
    } else {
      rank = rank + simd::select<W>(VI(k[j]) < key, VI(1), VI(0));  // AVX-512 masks are bit sets
    }
  }
  const simd::vimask<W> ihit(xsimd::bool_cast(hit));
  simd::select<W>(ihit, VI(n - 1) - rank, VI(W)).store_aligned(slot);
}

/// The smallest of W non-negative int32 keys, reduced with integer minima: the next node's address waits on this
/// reduction, and an integer minimum has a latency of 1 cycle against 4 for a float one.
template <int W>
inline std::int32_t reduce_min_keys(const simd::vint<W>& key) {
  if constexpr (W == 4) {
    __m128i a = key;
    a = _mm_min_epi32(a, _mm_shuffle_epi32(a, _MM_SHUFFLE(1, 0, 3, 2)));
    a = _mm_min_epi32(a, _mm_shuffle_epi32(a, _MM_SHUFFLE(2, 3, 0, 1)));
    return _mm_cvtsi128_si32(a);
  } else if constexpr (W == 8) {
    const __m256i a = key;
    return reduce_min_keys<4>(simd::vint<4>(_mm_min_epi32(_mm256_castsi256_si128(a), _mm256_extracti128_si256(a, 1))));
  } else {
    // The hit lanes' keys are finite non-negative floats and order as their bits.
    return std::bit_cast<std::int32_t>(simd::reduce_min<W>(simd::as_float<W>(key)));
  }
}

/// The lane that near_far_slots puts nearest (slot n - 1), for the same d2 and hit (at least one hit lane).
template <int W>
inline int nearest_lane(const simd::vfloat<W>& d2, const simd::vmask<W>& hit) {
  return int(reduce_min_keys<W>(order_keys<W>(d2, hit)) & 0xF);
}

}  // namespace mq::detail
