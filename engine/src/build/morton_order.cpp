#include "build/morton_order.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

#include "build/executor.hpp"

namespace mq::detail {
namespace {

/// The 10 low bits of v spread to every third bit (bit i -> bit 3i).
std::uint32_t spread_bits(std::uint32_t v) {
  v &= 0x3FFu;
  v = (v | (v << 16)) & 0x030000FFu;
  v = (v | (v << 8)) & 0x0300F00Fu;
  v = (v | (v << 4)) & 0x030C30C3u;
  v = (v | (v << 2)) & 0x09249249u;
  return v;
}

/// Per-axis cell mapping of a centroid box: cell = (c - lo) * scale, 0 on flat or overflowing axes.
struct MortonGrid {
  float lo[3], scale[3];
  explicit MortonGrid(const BuildBox& cbox) {
    for (int a = 0; a < 3; ++a) {
      const double ext = cbox.extent(a);
      const float s = ext > 0.0 ? float(1023.99 / ext) : 0.0f;
      lo[a] = cbox.lo[a];
      scale[a] = std::isfinite(s) ? s : 0.0f;
    }
  }
  std::uint32_t code(const PrimRef& ref) const {
    std::uint32_t code = 0;
    for (int a = 0; a < 3; ++a) {
      // centroid >= lo and both are finite, so cell is finite and >= 0; clamp it to the last cell.
      const float cell = std::min((ref.centroid(a) - lo[a]) * scale[a], 1023.0f);
      code |= spread_bits(static_cast<std::uint32_t>(cell >= 0.0f ? cell : 0.0f)) << a;
    }
    return code;
  }
};

}  // namespace

std::uint32_t morton_code(const PrimRef& ref, const BuildBox& cbox) { return MortonGrid(cbox).code(ref); }

std::vector<std::uint32_t> sort_by_morton(LargeVector<PrimRef>& refs, const BuildBox& cbox) {
  const std::size_t n = refs.size();
  // (code, position) keys, LSD radix sort in 3 passes of 10 bits (stable), then one permutation of the references.
  const MortonGrid grid(cbox);
  std::vector<std::uint64_t> keys(n), tmp(n);
  parallel_for(n, std::size_t{1} << 13, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) keys[i] = (std::uint64_t(grid.code(refs[i])) << 32) | i;
  });
  for (int pass = 0; pass < 3; ++pass) {
    const int shift = 32 + 10 * pass;
    std::vector<std::size_t> count(1025, 0);
    for (std::size_t i = 0; i < n; ++i) ++count[((keys[i] >> shift) & 0x3FF) + 1];
    for (int k = 0; k < 1024; ++k) count[k + 1] += count[k];
    for (std::size_t i = 0; i < n; ++i) tmp[count[(keys[i] >> shift) & 0x3FF]++] = keys[i];
    keys.swap(tmp);
  }
  LargeVector<PrimRef> sorted(n);
  std::vector<std::uint32_t> codes(n);
  parallel_for(n, std::size_t{1} << 13, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      sorted[i] = refs[keys[i] & 0xFFFFFFFFu];
      codes[i] = static_cast<std::uint32_t>(keys[i] >> 32);
    }
  });
  refs.swap(sorted);
  return codes;
}

std::size_t morton_split(const std::uint32_t* codes, std::size_t begin, std::size_t end) {
  const std::uint32_t diff = codes[begin] ^ codes[end - 1];
  if (diff == 0) return begin + (end - begin) / 2;
  const std::uint32_t bit = std::uint32_t{1} << (31 - std::countl_zero(diff));
  // Codes in the range share every bit above `bit`, so those with it clear come first.
  return std::size_t(std::partition_point(codes + begin, codes + end, [bit](std::uint32_t c) { return !(c & bit); }) -
                     codes);
}

}  // namespace mq::detail
