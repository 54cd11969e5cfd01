// BinnedSah::partition: the in-place split of a range at its planned SAH plane.
#include <algorithm>
#include <cstdint>
#include <vector>

#include "build/binned_sah.hpp"
#include "build/executor.hpp"
#include "build/sah_bins.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {

/// In-place two-sided partition by bucket; also grows the children's centroid boxes. Returns the split point.
/// The centroid is computed as in Binner::bin (same float operations), so every reference lands on the side its
/// bucket was counted on.
///
/// Two passes, so that no branch depends on the data: (1) classify every reference into a bit array (bit set: goes
/// right) and grow both centroid boxes by masked min/max (in fixed parallel chunks for big ranges: min/max merge
/// exactly in any order); (2) swap the k-th right-goer before the split point with the k-th left-goer from the
/// end, found by bit scans. These are exactly the pairs Hoare's scan swaps, so the order is the same as a
/// sequential Hoare partition (Hoare 1962; block-wise classification as in Edelkamp, Weiss 2016, "BlockQuicksort").
/// With `lbox` / `rbox` it grows the children's boxes too, the same way (for sampled splits, whose buckets saw only
/// some of the references).
std::size_t BinnedSah::partition(const BuildRange& r, BuildBox& lcbox, BuildBox& rcbox, BuildBox* lbox,
                                 BuildBox* rbox) const {
  using V = simd::vfloat<4>;
  const Binner binner(r.cbox, p_.bins);
  const int axis = r.split.axis;
  const float base = binner.base[axis], scale = binner.scale[axis];
  // Bucket int(min(k, last)) <= bin  <=>  k < bin + 1 for k in [0, +inf] (NaN: false, like the last bucket).
  const V limit(float(r.split.bin + 1));
  PrimRef* refs = refs_ + r.begin;
  const std::size_t n = r.size();
  const std::size_t words = (n + 63) / 64;
  std::uint64_t stack_bits[64];
  std::vector<std::uint64_t> heap_bits;
  std::uint64_t* bits = stack_bits;
  if (words > 64) {
    heap_bits.resize(words);
    bits = heap_bits.data();
  }

  struct Side {
    V llo = V(inf), lhi = V(-inf), rlo = V(inf), rhi = V(-inf);      // centroid boxes
    V blo_l = V(inf), bhi_l = V(-inf), blo_r = V(inf), bhi_r = V(-inf);  // boxes (only when asked for)
    std::size_t right = 0;
  };
  const bool boxes = lbox != nullptr;
  // Pass 1 over words [wb, we).
  auto classify = [&]<bool Boxes>(std::size_t wb, std::size_t we, Side& out) {
    const V half(0.5f), zero(0.0f), pinf(inf), ninf(-inf), vbase(base), vscale(scale);
    const simd::vint<4> pick(axis);
    const auto xyz = simd::mask_from_bits<4>(0x7);
    V llo = out.llo, lhi = out.lhi, rlo = out.rlo, rhi = out.rhi;
    V blo_l = out.blo_l, bhi_l = out.bhi_l, blo_r = out.blo_r, bhi_r = out.bhi_r;
    std::size_t right = 0;
    for (std::size_t w = wb; w < we; ++w) {
      std::uint64_t m = 0;
      const std::size_t e = std::min<std::size_t>(64, n - w * 64);
      const PrimRef* x = refs + w * 64;
      for (std::size_t b = 0; b < e; ++b) {
        const V lo = simd::load<4>(x[b].box.lo), hi = simd::load<4>(x[b].box.hi);
        const V c = half * simd::select<4>(xyz, lo, zero) + half * hi;
        // The same float operations as bin_range's lane `axis`: 0.5 lo + 0.5 hi, minus base, times scale; lane
        // `axis` of the comparison, broadcast to every lane (NaN compares false: the last bucket, right).
        const auto left = simd::permute<4>((c - vbase) * vscale, pick) < limit;
        m |= std::uint64_t(~simd::movemask<4>(left) & 1u) << b;
        llo = simd::min<4>(llo, simd::select<4>(left, c, pinf));
        lhi = simd::max<4>(lhi, simd::select<4>(left, c, ninf));
        rlo = simd::min<4>(rlo, simd::select<4>(left, pinf, c));
        rhi = simd::max<4>(rhi, simd::select<4>(left, ninf, c));
        if constexpr (Boxes) {
          blo_l = simd::min<4>(blo_l, simd::select<4>(left, lo, pinf));
          bhi_l = simd::max<4>(bhi_l, simd::select<4>(left, hi, ninf));
          blo_r = simd::min<4>(blo_r, simd::select<4>(left, pinf, lo));
          bhi_r = simd::max<4>(bhi_r, simd::select<4>(left, ninf, hi));
        }
      }
      bits[w] = m;
      right += std::size_t(__builtin_popcountll(m));
    }
    out.llo = llo, out.lhi = lhi, out.rlo = rlo, out.rhi = rhi;
    out.blo_l = blo_l, out.bhi_l = bhi_l, out.blo_r = blo_r, out.bhi_r = bhi_r;
    out.right = right;
  };
  auto classify_words = [&](std::size_t wb, std::size_t we, Side& out) {
    if (boxes)
      classify.template operator()<true>(wb, we, out);
    else
      classify.template operator()<false>(wb, we, out);
  };
  Side all;
  if (n >= parallel_bin_threshold) {
    const std::size_t chunk_words = bin_chunk(n) / 64;
    const std::size_t chunks = (words + chunk_words - 1) / chunk_words;
    std::vector<Side> part(chunks);
    parallel_for(chunks, 1, [&](std::size_t cb, std::size_t ce) {
      for (std::size_t c = cb; c < ce; ++c)
        classify_words(c * chunk_words, std::min(words, (c + 1) * chunk_words), part[c]);
    });
    for (const Side& p : part) {
      all.llo = simd::min<4>(all.llo, p.llo), all.lhi = simd::max<4>(all.lhi, p.lhi);
      all.rlo = simd::min<4>(all.rlo, p.rlo), all.rhi = simd::max<4>(all.rhi, p.rhi);
      all.blo_l = simd::min<4>(all.blo_l, p.blo_l), all.bhi_l = simd::max<4>(all.bhi_l, p.bhi_l);
      all.blo_r = simd::min<4>(all.blo_r, p.blo_r), all.bhi_r = simd::max<4>(all.bhi_r, p.bhi_r);
      all.right += p.right;
    }
  } else {
    classify_words(0, words, all);
  }
  simd::store<4>(lcbox.lo, all.llo), simd::store<4>(lcbox.hi, all.lhi);
  simd::store<4>(rcbox.lo, all.rlo), simd::store<4>(rcbox.hi, all.rhi);
  if (boxes) {
    simd::store<4>(lbox->lo, all.blo_l), simd::store<4>(lbox->hi, all.bhi_l);
    simd::store<4>(rbox->lo, all.blo_r), simd::store<4>(rbox->hi, all.bhi_r);
  }

  // Pass 2: right-goers in [0, mid) pair with left-goers in [mid, n), scanned inwards from both ends: the k-th
  // right-goer from the front swaps with the k-th left-goer from the back.
  const std::size_t mid = n - all.right;
  auto below = [](std::size_t k) { return k >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << k) - 1; };
  // Word w's right-goers before mid, and its left-goers from mid on.
  auto right_goers = [&](std::size_t w) { return w * 64 < mid ? bits[w] & below(mid - w * 64) : std::uint64_t{0}; };
  auto left_goers = [&](std::size_t w) {
    return ~bits[w] & below(n - w * 64) & ~below(mid > w * 64 ? mid - w * 64 : 0);
  };
  // Swaps the right-goers of words [wi, wi_end) (ascending) with the left-goers from word wj down, starting after
  // the `skip` highest left-goers of word wj.
  auto swap_pairs = [&](std::size_t wi, std::size_t wi_end, std::size_t wj, std::size_t skip) {
    std::uint64_t mj = left_goers(wj);
    for (; skip > 0; --skip) mj &= ~(std::uint64_t{1} << (63 - __builtin_clzll(mj)));
    for (; wi < wi_end; ++wi)
      for (std::uint64_t mi = right_goers(wi); mi != 0; mi &= mi - 1) {
        while (mj == 0) mj = left_goers(--wj);
        const int jb = 63 - __builtin_clzll(mj);
        std::swap(refs[wi * 64 + std::size_t(__builtin_ctzll(mi))], refs[wj * 64 + std::size_t(jb)]);
        mj &= ~(std::uint64_t{1} << jb);
      }
  };
  const std::size_t left_words = (mid + 63) / 64;
  if (all.right == 0 || mid == 0) return r.begin + mid;
  if (n < parallel_bin_threshold) {
    swap_pairs(0, left_words, words - 1, 0);
    return r.begin + mid;
  }
  // Big ranges: chunks of the front words in parallel. Chunk c's right-goers have pair ranks from first[c] on;
  // its partners start at the left-goer of that rank from the back, found from per-chunk counts of the back
  // words. The pairs, hence the result, are exactly the sequential scan's.
  const std::size_t chunk_words = bin_chunk(n) / 64;
  const std::size_t front_chunks = (left_words + chunk_words - 1) / chunk_words;
  const std::size_t all_chunks = (words + chunk_words - 1) / chunk_words;
  std::vector<std::size_t> first(front_chunks + 1, 0), back(all_chunks + 1, 0);
  for (std::size_t c = 0; c < front_chunks; ++c) {
    std::size_t k = 0;
    for (std::size_t w = c * chunk_words, e = std::min(left_words, w + chunk_words); w < e; ++w)
      k += std::size_t(__builtin_popcountll(right_goers(w)));
    first[c + 1] = first[c] + k;
  }
  // back[d]: left-goers in chunks d, d + 1, ..., so chunk d holds the pair ranks [back[d + 1], back[d]),
  // counted from its highest word down.
  for (std::size_t d = all_chunks; d-- > 0;) {
    std::size_t k = 0;
    for (std::size_t w = d * chunk_words, e = std::min(words, w + chunk_words); w < e; ++w)
      k += std::size_t(__builtin_popcountll(left_goers(w)));
    back[d] = back[d + 1] + k;
  }
  parallel_for(front_chunks, 1, [&](std::size_t cb, std::size_t ce) {
    for (std::size_t c = cb; c < ce; ++c) {
      if (first[c + 1] == first[c]) continue;
      const std::size_t rank = first[c];
      // The back chunk holding rank `rank`: the highest d whose chunks from d up hold more than `rank` left-goers.
      std::size_t d = all_chunks - 1;
      while (back[d] <= rank) --d;
      std::size_t skip = rank - back[d + 1];
      std::size_t wj = std::min(words, (d + 1) * chunk_words) - 1;
      for (;;) {
        const std::size_t k = std::size_t(__builtin_popcountll(left_goers(wj)));
        if (skip < k) break;
        skip -= k;
        --wj;
      }
      swap_pairs(c * chunk_words, std::min(left_words, (c + 1) * chunk_words), wj, skip);
    }
  });
  return r.begin + mid;
}

}  // namespace mq::detail
