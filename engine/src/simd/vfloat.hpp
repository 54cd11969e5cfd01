#pragma once
// The SIMD layer: the only place in meshquery that includes xsimd (8.1 API) or raw x86 intrinsics. Kernels are
// written against these aliases and free functions, templated on the lane count, and never see an ISA #if.
//
//   vfloat<W>, vint<W>, vmask<W>   W = 4 (SSE4.2, VEX-encoded under AVX), 8 (AVX2), 16 (AVX-512F, only when the
//                                  build targets it: check has_lanes<16>; otherwise process 16 items as 2 x 8)
//   load / loadu / store           aligned and unaligned float loads; load_int for uint32 lanes (prim ids, refs)
//   gather_int                     32-bit words from lane-wise indices
//   fmadd / fmsub                  a*b+c and a*b-c, fused (one rounding) whenever the ISA has FMA
//   select, min, max, abs          lane-wise (min/max: see max_or_acc for NaN-tolerant accumulation)
//   movemask, mask_from_bits       vmask <-> bit set (bit i = lane i), for bit iteration with first_bit/clear_first
//   reduce_min, reduce_max         horizontal reductions
//
// Floating-point contraction: the project compiles with -ffp-contract=off, so `a * b - c * d` written with these
// types rounds after every operation exactly like the scalar code it mirrors; only fmadd/fmsub fuse.
#include <cstdint>

// GCC 12's AVX-512 intrinsics initialise their pass-through operands with `__Y = __Y` (GCC bug 105593) and trip
// -Wmaybe-uninitialized wherever they are inlined; the warning is located in these headers, so silence it here.
// Clang has no -Wmaybe-uninitialized (and would warn about the unknown name), so the pragma is GCC-only.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <immintrin.h>

#include <xsimd/xsimd.hpp>
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

namespace mq::detail::simd {

#if !defined(__SSE4_2__) || !defined(__AVX2__)
#error "meshquery's SIMD layer needs at least AVX2 (configure with -DMQ_PORTABLE=ON for the AVX2+FMA baseline)"
#endif

/// The xsimd architecture tag for W float lanes.
template <int W>
struct ArchFor;
template <>
struct ArchFor<4> {
  using type = xsimd::sse4_2;
};
template <>
struct ArchFor<8> {
#if XSIMD_WITH_FMA3_AVX2
  using type = xsimd::fma3<xsimd::avx2>;
#else
  using type = xsimd::avx2;
#endif
};
#if defined(__AVX512F__)
template <>
struct ArchFor<16> {
  using type = xsimd::avx512f;
};
/// The widest native float vector of this build.
inline constexpr int max_lanes = 16;
#else
inline constexpr int max_lanes = 8;
#endif

/// True when vfloat<W> exists in this build (W = 4 and 8 always; 16 with AVX-512F).
template <int W>
inline constexpr bool has_lanes = (W == 4 || W == 8 || (W == 16 && max_lanes == 16));

template <int W>
using arch_t = typename ArchFor<W>::type;
template <int W>
using vfloat = xsimd::batch<float, arch_t<W>>;
template <int W>
using vint = xsimd::batch<std::int32_t, arch_t<W>>;
template <int W>
using vmask = xsimd::batch_bool<float, arch_t<W>>;
template <int W>
using vimask = xsimd::batch_bool<std::int32_t, arch_t<W>>;

// ---- loads and stores (aligned: the BVH layouts align every SoA array to its vector width) ----

template <int W>
inline vfloat<W> load(const float* p) {
  return vfloat<W>::load_aligned(p);
}
template <int W>
inline vfloat<W> loadu(const float* p) {
  return vfloat<W>::load_unaligned(p);
}
template <int W>
inline vint<W> load_int(const std::uint32_t* p) {
  return vint<W>::load_aligned(reinterpret_cast<const std::int32_t*>(p));
}
template <int W>
inline vint<W> loadu_int(const std::uint32_t* p) {
  return vint<W>::load_unaligned(reinterpret_cast<const std::int32_t*>(p));
}
/// Lane-wise gather of 32-bit words: lane i = base[index[i]]. Every index must be >= 0 and in bounds. (Raw AVX2 /
/// AVX-512 gathers: xsimd 8.1's integer gather falls back to lane-by-lane inserts.)
template <int W>
inline vint<W> gather_int(const std::uint32_t* base, const vint<W>& index) {
  const auto* b = reinterpret_cast<const int*>(base);
  if constexpr (W == 4) {
    return _mm_i32gather_epi32(b, index, 4);
  } else if constexpr (W == 8) {
    return _mm256_i32gather_epi32(b, index, 4);
  } else {
#if defined(__AVX512F__)
    return _mm512_i32gather_epi32(index, b, 4);
#endif
  }
}
template <int W>
inline void store(float* p, const vfloat<W>& v) {
  v.store_aligned(p);
}
template <int W>
inline void storeu(float* p, const vfloat<W>& v) {
  v.store_unaligned(p);
}
template <int W>
inline void store_int(std::uint32_t* p, const vint<W>& v) {
  v.store_aligned(reinterpret_cast<std::int32_t*>(p));
}

// ---- arithmetic ----

/// a * b + c with a single rounding when the ISA has FMA (always for W >= 8; W = 4 needs __FMA__).
template <int W>
inline vfloat<W> fmadd(const vfloat<W>& a, const vfloat<W>& b, const vfloat<W>& c) {
  if constexpr (W == 4) {
#if defined(__FMA__)
    return vfloat<4>(_mm_fmadd_ps(a, b, c));
#else
    return a * b + c;
#endif
  } else if constexpr (W == 8) {
    return vfloat<8>(_mm256_fmadd_ps(a, b, c));
  } else {
#if defined(__AVX512F__)
    return vfloat<W>(_mm512_fmadd_ps(a, b, c));
#endif
  }
}

/// a * b - c with a single rounding when the ISA has FMA.
template <int W>
inline vfloat<W> fmsub(const vfloat<W>& a, const vfloat<W>& b, const vfloat<W>& c) {
  if constexpr (W == 4) {
#if defined(__FMA__)
    return vfloat<4>(_mm_fmsub_ps(a, b, c));
#else
    return a * b - c;
#endif
  } else if constexpr (W == 8) {
    return vfloat<8>(_mm256_fmsub_ps(a, b, c));
  } else {
#if defined(__AVX512F__)
    return vfloat<W>(_mm512_fmsub_ps(a, b, c));
#endif
  }
}

/// c - a * b with a single rounding when the ISA has FMA.
template <int W>
inline vfloat<W> fnmadd(const vfloat<W>& a, const vfloat<W>& b, const vfloat<W>& c) {
  if constexpr (W == 4) {
#if defined(__FMA__)
    return vfloat<4>(_mm_fnmadd_ps(a, b, c));
#else
    return c - a * b;
#endif
  } else if constexpr (W == 8) {
    return vfloat<8>(_mm256_fnmadd_ps(a, b, c));
  } else {
#if defined(__AVX512F__)
    return vfloat<W>(_mm512_fnmadd_ps(a, b, c));
#endif
  }
}

template <int W>
inline vfloat<W> select(const vmask<W>& m, const vfloat<W>& a, const vfloat<W>& b) {
  return xsimd::select(m, a, b);
}
template <int W>
inline vint<W> select(const vimask<W>& m, const vint<W>& a, const vint<W>& b) {
  return xsimd::select(m, a, b);
}
template <int W>
inline vfloat<W> min(const vfloat<W>& a, const vfloat<W>& b) {
  return xsimd::min(a, b);
}
template <int W>
inline vfloat<W> max(const vfloat<W>& a, const vfloat<W>& b) {
  return xsimd::max(a, b);
}
/// Lane-wise max(a, acc) that keeps `acc` where `a` is NaN (NaN never wins): the Williams et al. 2005 slab-test
/// convention, so a 0 * inf slab (ray parallel to a plane it lies in) does not constrain the interval.
template <int W>
inline vfloat<W> max_or_acc(const vfloat<W>& a, const vfloat<W>& acc) {
  if constexpr (W == 4) {
    return _mm_max_ps(a, acc);  // a > acc ? a : acc, exactly
  } else if constexpr (W == 8) {
    return _mm256_max_ps(a, acc);
  } else {
    return xsimd::select(a > acc, a, acc);
  }
}
/// Lane-wise min(a, acc) that keeps `acc` where `a` is NaN: a < acc ? a : acc, which is exactly what x86's
/// minps computes (the second operand wins unless the first is smaller).
template <int W>
inline vfloat<W> min_or_acc(const vfloat<W>& a, const vfloat<W>& acc) {
  if constexpr (W == 4) {
    return _mm_min_ps(a, acc);
  } else if constexpr (W == 8) {
    return _mm256_min_ps(a, acc);
  } else {
    return xsimd::select(a < acc, a, acc);
  }
}
template <int W>
inline vfloat<W> abs(const vfloat<W>& a) {
  return xsimd::abs(a);
}

/// Reinterprets the bits of float lanes as int32 lanes and back.
template <int W>
inline vint<W> as_int(const vfloat<W>& a) {
  return xsimd::bitwise_cast<vint<W>>(a);
}
template <int W>
inline vfloat<W> as_float(const vint<W>& a) {
  return xsimd::bitwise_cast<vfloat<W>>(a);
}
/// Lane i of the result is lane idx[i] of v (every idx in [0, W)).
template <int W>
inline vfloat<W> permute(const vfloat<W>& v, const vint<W>& idx) {
  if constexpr (W == 4) {
    return _mm_permutevar_ps(v, idx);
  } else if constexpr (W == 8) {
    return _mm256_permutevar8x32_ps(v, idx);
  } else {
#if defined(__AVX512F__)
    return _mm512_permutexvar_ps(idx, v);
#endif
  }
}
/// Lane-wise float -> int32 conversion rounding toward zero (lanes must be in int32 range).
template <int W>
inline vint<W> truncate_to_int(const vfloat<W>& a) {
  if constexpr (W == 4) {
    return _mm_cvttps_epi32(a);
  } else if constexpr (W == 8) {
    return _mm256_cvttps_epi32(a);
  } else {
    return xsimd::to_int(a);
  }
}
/// Lane-wise int32 -> float conversion (exact below 2^24).
template <int W>
inline vfloat<W> to_float(const vint<W>& a) {
  return xsimd::to_float(a);
}
/// Converts an int32 lane mask into a float lane mask (same lanes).
template <int W>
inline vmask<W> as_fmask(const vimask<W>& m) {
  return xsimd::bool_cast(m);
}

// ---- masks and bits ----

/// Bit i set <=> lane i of m is true.
template <int W>
inline std::uint32_t movemask(const vmask<W>& m) {
  if constexpr (W == 4) {
    return static_cast<std::uint32_t>(_mm_movemask_ps(m));
  } else if constexpr (W == 8) {
    return static_cast<std::uint32_t>(_mm256_movemask_ps(m));
  } else {
#if defined(__AVX512F__)
    return static_cast<std::uint32_t>(static_cast<__mmask16>(m));
#endif
  }
}

/// Bit i set <=> the sign bit of lane i of v is set (negative numbers, -0 and negative NaNs).
template <int W>
inline std::uint32_t sign_bits(const vfloat<W>& v) {
  if constexpr (W == 4) {
    return static_cast<std::uint32_t>(_mm_movemask_ps(v));
  } else if constexpr (W == 8) {
    return static_cast<std::uint32_t>(_mm256_movemask_ps(v));
  } else {
#if defined(__AVX512F__)
    return static_cast<std::uint32_t>(_mm512_cmplt_epi32_mask(_mm512_castps_si512(v), _mm512_setzero_si512()));
#endif
  }
}

/// Lane indices 0, 1, ..., W-1.
template <int W>
inline vint<W> lane_index() {
  alignas(64) static constexpr std::int32_t idx[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};
  return vint<W>::load_aligned(idx);
}

/// The mask whose lane i is true <=> bit i of `bits` is set (inverse of movemask).
template <int W>
inline vmask<W> mask_from_bits(std::uint32_t bits) {
  alignas(64) static constexpr std::int32_t bit[16] = {1 << 0,  1 << 1,  1 << 2,  1 << 3,  1 << 4,  1 << 5,
                                                        1 << 6,  1 << 7,  1 << 8,  1 << 9,  1 << 10, 1 << 11,
                                                        1 << 12, 1 << 13, 1 << 14, 1 << 15};
  const vint<W> lane_bit = vint<W>::load_aligned(bit);
  return as_fmask<W>((vint<W>(static_cast<std::int32_t>(bits)) & lane_bit) != vint<W>(0));
}

/// Index of the lowest set bit. Precondition: m != 0.
inline int first_bit(std::uint32_t m) { return __builtin_ctz(m); }
/// m without its lowest set bit.
inline std::uint32_t clear_first(std::uint32_t m) { return m & (m - 1); }
/// Number of set bits.
inline int popcount(std::uint32_t m) { return __builtin_popcount(m); }

// ---- transposes ----

/// Reads 8 consecutive records of 8 floats (e.g. 8 mq::Ray, 32 bytes each; any alignment) and returns them
/// transposed in registers: lane i of out[j] = in[i * 8 + j].
inline void transpose_8x8(const float* in, vfloat<8> (&out)[8]) {
  __m256 r[8];
  for (int i = 0; i < 8; ++i) r[i] = _mm256_loadu_ps(in + 8 * i);
  __m256 t[8];
  for (int i = 0; i < 8; i += 2) {
    t[i] = _mm256_unpacklo_ps(r[i], r[i + 1]);
    t[i + 1] = _mm256_unpackhi_ps(r[i], r[i + 1]);
  }
  __m256 u[8];
  for (int i = 0; i < 8; i += 4) {
    u[i] = _mm256_shuffle_ps(t[i], t[i + 2], _MM_SHUFFLE(1, 0, 1, 0));
    u[i + 1] = _mm256_shuffle_ps(t[i], t[i + 2], _MM_SHUFFLE(3, 2, 3, 2));
    u[i + 2] = _mm256_shuffle_ps(t[i + 1], t[i + 3], _MM_SHUFFLE(1, 0, 1, 0));
    u[i + 3] = _mm256_shuffle_ps(t[i + 1], t[i + 3], _MM_SHUFFLE(3, 2, 3, 2));
  }
  for (int j = 0; j < 4; ++j) {
    out[j] = _mm256_permute2f128_ps(u[j], u[j + 4], 0x20);
    out[j + 4] = _mm256_permute2f128_ps(u[j], u[j + 4], 0x31);
  }
}

#if defined(__AVX512F__)
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push  // GCC bug 105593: the insert's undefined pass-through operand
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
/// The 16 lanes lo[0..7], hi[0..7].
inline vfloat<16> concat(const vfloat<8>& lo, const vfloat<8>& hi) {
  return _mm512_castpd_ps(_mm512_insertf64x4(_mm512_castps_pd(_mm512_castps256_ps512(lo)), _mm256_castps_pd(hi), 1));
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
#endif

/// Reads 8 consecutive records of 8 floats (e.g. 8 mq::Ray, 32 bytes each; any alignment) and writes them
/// transposed: out[j * out_stride + i] = in[i * 8 + j]. `out` rows must be 32-byte aligned.
inline void transpose_8x8(const float* in, float* out, int out_stride) {
  vfloat<8> rows[8];
  transpose_8x8(in, rows);
  for (int j = 0; j < 8; ++j) _mm256_store_ps(out + j * out_stride, rows[j]);
}

// ---- horizontal reductions ----

/// Minimum over all lanes (NaN lanes: unspecified; callers reduce NaN-free vectors).
template <int W>
inline float reduce_min(const vfloat<W>& v) {
  if constexpr (W == 4) {
    __m128 a = v;
    a = _mm_min_ps(a, _mm_shuffle_ps(a, a, _MM_SHUFFLE(1, 0, 3, 2)));
    a = _mm_min_ps(a, _mm_shuffle_ps(a, a, _MM_SHUFFLE(2, 3, 0, 1)));
    return _mm_cvtss_f32(a);
  } else if constexpr (W == 8) {
    __m256 a = v;
    return reduce_min<4>(vfloat<4>(_mm_min_ps(_mm256_castps256_ps128(a), _mm256_extractf128_ps(a, 1))));
  } else {
#if defined(__AVX512F__)
    // (not _mm512_reduce_min_ps: GCC 12's version trips -Wmaybe-uninitialized)
    __m512 a = v;
    a = _mm512_min_ps(a, _mm512_shuffle_f32x4(a, a, _MM_SHUFFLE(1, 0, 3, 2)));
    return reduce_min<8>(vfloat<8>(_mm512_castps512_ps256(a)));
#endif
  }
}

/// Maximum over all lanes (NaN lanes: unspecified).
template <int W>
inline float reduce_max(const vfloat<W>& v) {
  if constexpr (W == 4) {
    __m128 a = v;
    a = _mm_max_ps(a, _mm_shuffle_ps(a, a, _MM_SHUFFLE(1, 0, 3, 2)));
    a = _mm_max_ps(a, _mm_shuffle_ps(a, a, _MM_SHUFFLE(2, 3, 0, 1)));
    return _mm_cvtss_f32(a);
  } else if constexpr (W == 8) {
    __m256 a = v;
    return reduce_max<4>(vfloat<4>(_mm_max_ps(_mm256_castps256_ps128(a), _mm256_extractf128_ps(a, 1))));
  } else {
#if defined(__AVX512F__)
    // (not _mm512_reduce_max_ps: GCC 12's version trips -Wmaybe-uninitialized)
    __m512 a = v;
    a = _mm512_max_ps(a, _mm512_shuffle_f32x4(a, a, _MM_SHUFFLE(1, 0, 3, 2)));
    return reduce_max<8>(vfloat<8>(_mm512_castps512_ps256(a)));
#endif
  }
}

/// Lane i of v as a scalar (for rare per-lane work such as a double-precision fallback).
template <int W>
inline float lane(const vfloat<W>& v, int i) {
  alignas(64) float tmp[W];
  v.store_aligned(tmp);
  return tmp[i];
}

}  // namespace mq::detail::simd
