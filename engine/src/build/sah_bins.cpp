#include "build/sah_bins.hpp"

#include <bit>
#include <limits>
#include <type_traits>

#include "simd/vfloat.hpp"

namespace mq::detail {
namespace {

/// Grows each reference's bucket on every axis by its box. The bucket index is computed for the three axes at
/// once with the same float operations as Binner::bin (so partition() agrees bit for bit); each bucket grows by one
/// 8-lane min of (lo, -hi). `Sets` independent bucket sets take the references in turn (merged at the end), so
/// consecutive references falling into the same bucket do not wait on each other's store.
template <int Sets>
void bin_range(const PrimRef* refs, std::size_t count, std::size_t stride, const Binner& binner, Bins* sets) {
  using V = simd::vfloat<4>;
  using V8 = simd::vfloat<8>;
  for (int s = 0; s < Sets; ++s) sets[s].reset(binner.bins);
  alignas(16) const float base4[4] = {binner.base[0], binner.base[1], binner.base[2], 0.0f};
  alignas(16) const float scale4[4] = {binner.scale[0], binner.scale[1], binner.scale[2], 0.0f};
  alignas(32) const std::uint32_t sign8[8] = {0, 0, 0, 0, 0x80000000u, 0x80000000u, 0x80000000u, 0x80000000u};
  const V base = simd::load<4>(base4), scale = simd::load<4>(scale4);
  const V last(binner.last), half(0.5f), zero(0.0f);
  const simd::vint<8> sign = simd::load_int<8>(sign8);
  const auto xyz = simd::mask_from_bits<4>(0x7);
  auto one = [&](const PrimRef& ref, Bins& bins) {
    const V lo = simd::load<4>(ref.box.lo), hi = simd::load<4>(ref.box.hi);
    // (lo, -hi) by flipping sign bits: no arithmetic, so the id bits in lane 3 (often denormal floats) are inert.
    const V8 lo_neg_hi = simd::as_float<8>(simd::as_int<8>(simd::load<8>(ref.box.lo)) ^ sign);
    const V c = half * simd::select<4>(xyz, lo, zero) + half * hi;
    // k < last ? k : last, also mapping NaN (inf * 0 on a flat axis) to the last bucket; then truncated, like
    // Binner::bin's conversion (k is in [0, last]).
    alignas(16) std::uint32_t kf[4];
    simd::store_int<4>(kf, simd::truncate_to_int<4>(simd::min_or_acc<4>((c - base) * scale, last)));
    for (int a = 0; a < 3; ++a) {
      const std::uint32_t kb = kf[a];
      float* b = bins.box[a][kb];
      simd::store<8>(b, simd::min<8>(simd::load<8>(b), lo_neg_hi));
      ++bins.count[a][kb];
    }
  };
  std::size_t i = 0;
  if (stride == 1) {
    for (; i + Sets <= count; i += Sets)
      for (int s = 0; s < Sets; ++s) one(refs[i + s], sets[s]);
  } else {
    for (; i + Sets <= count; i += Sets)
      for (int s = 0; s < Sets; ++s) one(refs[(i + s) * stride], sets[s]);
  }
  for (; i < count; ++i) one(refs[i * stride], sets[0]);
  for (int s = 1; s < Sets; ++s) sets[0].add(sets[s], binner.bins);
}

/// Half area of a (lo, -hi) box: lo + (-hi) is the negated extent, exactly, so the products (and the area) have
/// the bits of BuildBox::half_area_float (T = float) or BuildBox::half_area (T = double) of the same box.
template <class T>
T neg_box_area(const float* b) {
  const T nx = T(b[0]) + T(b[4]), ny = T(b[1]) + T(b[5]), nz = T(b[2]) + T(b[6]);
  return nx * ny + ny * nz + nz * nx;
}

/// The half areas of boxes[0, n) ((lo, -hi) boxes; rows up to n rounded up to 8 must be readable). Float: eight
/// at a time, transposed so each lane computes neg_box_area<float> of one box (same operations, same bits).
template <class T>
void neg_box_areas(const float (*boxes)[8], int n, T* out) {
  if constexpr (std::is_same_v<T, float>) {
    using V8 = simd::vfloat<8>;
    alignas(32) float t[8][8];
    for (int k = 0; k < n; k += 8) {
      simd::transpose_8x8(boxes[k], t[0], 8);
      const V8 nx = simd::load<8>(t[0]) + simd::load<8>(t[4]);
      const V8 ny = simd::load<8>(t[1]) + simd::load<8>(t[5]);
      const V8 nz = simd::load<8>(t[2]) + simd::load<8>(t[6]);
      simd::store<8>(out + k, nx * ny + ny * nz + nz * nx);
    }
  } else {
    for (int k = 0; k < n; ++k) out[k] = neg_box_area<double>(boxes[k]);
  }
}

}  // namespace

/// Two bucket sets when there are enough references to pay for the merge.
void bin_refs(const PrimRef* refs, std::size_t count, std::size_t stride, const Binner& binner, Bins& bins) {
  if (count >= 128) {
    Bins sets[2];
    bin_range<2>(refs, count, stride, binner, sets);
    bins = sets[0];
  } else {
    bin_range<1>(refs, count, stride, binner, &bins);
  }
}

namespace {

/// Plane costs of one axis in double (T: the type of the areas): cost[k] for k < nb - 1, +inf for invalid planes.
template <class T>
void double_costs(const float (*left)[8], const float (*right)[8], const std::uint32_t* left_count,
                  const std::uint32_t* right_count, const std::uint32_t* count, int nb, double ci, int block_shift,
                  double* cost) {
  const std::uint32_t round = (1u << block_shift) - 1;
  const std::uint64_t inf_bits = std::bit_cast<std::uint64_t>(std::numeric_limits<double>::infinity());
  alignas(32) T left_area[max_bins], right_area[max_bins];
  neg_box_areas<T>(left, nb, left_area);
  neg_box_areas<T>(right, nb, right_area);
  for (int k = 0; k < nb - 1; ++k) {
    const double c = ci * (double(left_area[k]) * double((left_count[k] + round) >> block_shift) +
                           double(right_area[k + 1]) * double((right_count[k + 1] + round) >> block_shift));
    // Invalid planes cost +inf, chosen with integer masks: a branch here would be unpredictable.
    const std::uint64_t keep = std::uint64_t{0} - std::uint64_t((count[k] != 0) & (right_count[k + 1] != 0));
    cost[k] = std::bit_cast<double>((std::bit_cast<std::uint64_t>(c) & keep) | (inf_bits & ~keep));
  }
}

/// The lowest cost among cost[0, planes) and the first plane that has it (+inf and -1 when every plane is
/// invalid). The minimum over four independent chains first, then the first plane equal to it: the same plane as a
/// running `cost[k] < best` scan, without that scan's loop-carried compare-and-select chain. Costs are finite or
/// +inf, never NaN. `cost` must have room for planes rounded up to 4.
double first_lowest(double* cost, int planes, int& plane) {
  const int padded4 = (planes + 3) & ~3;
  for (int k = planes; k < padded4; ++k) cost[k] = std::numeric_limits<double>::infinity();
  double m[4];
  for (int j = 0; j < 4; ++j) m[j] = std::numeric_limits<double>::infinity();
  for (int k = 0; k < padded4; k += 4)
    for (int j = 0; j < 4; ++j) m[j] = cost[k + j] < m[j] ? cost[k + j] : m[j];
  const double m01 = m[1] < m[0] ? m[1] : m[0], m23 = m[3] < m[2] ? m[3] : m[2];
  const double lowest = m23 < m01 ? m23 : m01;
  plane = -1;
  if (lowest == std::numeric_limits<double>::infinity()) return lowest;
  plane = 0;
  while (!(cost[plane] == lowest)) ++plane;
  return lowest;
}

/// FloatCosts: the lowest plane cost of one axis in float, eight planes per vector, and the first plane that has
/// it (-1: no valid plane). cost = ci * (A_l * blocks_l + A_r * blocks_r), each operation rounded in float.
/// Rows past nb of `left` / `right` and entries past nb of the counts are padding (+inf boxes, zero counts).
float float_lowest(const float (*left)[8], const float (*right)[8], const std::uint32_t* left_count,
                   const std::uint32_t* right_count, const std::uint32_t* count, int nb, float ci, int block_shift,
                   int& plane) {
  using V8 = simd::vfloat<8>;
  using I8 = simd::vint<8>;
  alignas(32) float left_area[max_bins + 8], right_area[max_bins + 8];
  neg_box_areas<float>(left, nb, left_area);
  neg_box_areas<float>(right + 1, nb - 1, right_area);  // right_area[k]: the right side of plane k (row k + 1)
  const int planes = nb - 1;
  const I8 round(static_cast<std::int32_t>((1u << block_shift) - 1)), zero(0);
  const V8 cv(ci), pinf(inf);
  V8 cost[max_bins / 8];
  V8 lowest = pinf;
  for (int k = 0, v = 0; k < planes; k += 8, ++v) {
    const I8 nl = simd::loadu_int<8>(left_count + k), nr = simd::loadu_int<8>(right_count + k + 1);
    const I8 nk = simd::loadu_int<8>(count + k);
    const V8 bl = simd::to_float<8>((nl + round) >> block_shift), br = simd::to_float<8>((nr + round) >> block_shift);
    const V8 c = cv * (simd::load<8>(left_area + k) * bl + simd::load<8>(right_area + k) * br);
    // Padding planes (k >= planes) have an empty right side (zero counts), so they are invalid like empty buckets.
    const auto valid = simd::as_fmask<8>((nk != zero) && (nr != zero));
    cost[v] = simd::select<8>(valid, c, pinf);
    lowest = simd::min<8>(lowest, cost[v]);
  }
  const float m = simd::reduce_min<8>(lowest);
  plane = -1;
  if (!(m < inf)) return m;
  for (int v = 0;; ++v) {
    const std::uint32_t eq = simd::movemask<8>(cost[v] == V8(m));
    if (eq != 0) {
      plane = v * 8 + simd::first_bit(eq);
      return m;
    }
  }
}

}  // namespace

/// The binned sweep of every splittable axis. For each plane k (between buckets k and k+1) the cost is
/// C_i (A_l blocks_l + A_r blocks_r); a plane counts only when bucket k and the right side are not empty (a plane
/// after an empty bucket has the same sides and cost as the one before it, which wins the tie). The cheapest plane
/// wins; ties: the lowest axis, then the lowest plane. Updates best_cost / best and returns true when some plane
/// was taken; `left_box` / `right_box` receive the (lo, -hi) boxes of the winner's sides.
template <class T>
bool sweep(const Bins& bins, const bool* splittable, int nb, double ci, int block_shift, double& best_cost,
           Split& best, float* left_box, float* right_box) {
  using V8 = simd::vfloat<8>;
  // Rows past nb hold empty boxes up to the last row any reader touches: neg_box_areas reads left rows up to nb
  // rounded up to 8 (minus one), and FloatCosts reads right rows 1 .. (nb - 1 rounded up to 8).
  const int padded = ((nb + 7) & ~7) + 1;
  alignas(32) float right[3][max_bins + 8][8];  // right[a][k]: union of buckets k..nb-1
  alignas(32) float left[3][max_bins + 8][8];   // left[a][k]: union of buckets 0..k
  // Counts padded with zeros past nb (FloatCosts reads eight at a time).
  alignas(32) std::uint32_t right_count[3][max_bins + 8], left_count[3][max_bins + 8], count[3][max_bins + 8];
  // Both prefix sweeps, the three axes interleaved (independent min chains); rows past nb padded with empties.
  for (int a = 0; a < 3; ++a) {
    for (int k = nb; k < padded; ++k) simd::store<8>(left[a][k], V8(inf)), simd::store<8>(right[a][k], V8(inf));
    for (int k = nb; k < nb + 8; ++k) left_count[a][k] = right_count[a][k] = count[a][k] = 0;
  }
  {
    V8 acc[3] = {V8(inf), V8(inf), V8(inf)};
    std::uint32_t cnt[3] = {0, 0, 0};
    for (int k = nb - 1; k >= 0; --k)
      for (int a = 0; a < 3; ++a) {
        acc[a] = simd::min<8>(acc[a], simd::load<8>(bins.box[a][k]));
        simd::store<8>(right[a][k], acc[a]);
        right_count[a][k] = cnt[a] += bins.count[a][k];
        count[a][k] = bins.count[a][k];
      }
  }
  {
    V8 acc[3] = {V8(inf), V8(inf), V8(inf)};
    std::uint32_t cnt[3] = {0, 0, 0};
    for (int k = 0; k < nb; ++k)
      for (int a = 0; a < 3; ++a) {
        acc[a] = simd::min<8>(acc[a], simd::load<8>(bins.box[a][k]));
        simd::store<8>(left[a][k], acc[a]);
        left_count[a][k] = cnt[a] += bins.count[a][k];
      }
  }
  bool found = false;
  for (int a = 0; a < 3; ++a) {
    if (!splittable[a]) continue;
    int plane;
    double axis_best;
    if constexpr (std::is_same_v<T, FloatCosts>) {
      axis_best = float_lowest(left[a], right[a], left_count[a], right_count[a], count[a], nb, float(ci),
                               block_shift, plane);
    } else {
      alignas(32) double cost[max_bins];
      double_costs<T>(left[a], right[a], left_count[a], right_count[a], count[a], nb, ci, block_shift, cost);
      axis_best = first_lowest(cost, nb - 1, plane);
    }
    // Strictly below best_cost: ties keep the earlier axis.
    if (plane >= 0 && axis_best < best_cost) {
      best_cost = axis_best;
      best.kind = Split::sah;
      best.axis = a;
      best.bin = plane;
      found = true;
    }
  }
  if (found) {
    simd::store<8>(left_box, simd::load<8>(left[best.axis][best.bin]));
    simd::store<8>(right_box, simd::load<8>(right[best.axis][best.bin + 1]));
  }
  return found;
}

template bool sweep<float>(const Bins&, const bool*, int, double, int, double&, Split&, float*, float*);
template bool sweep<double>(const Bins&, const bool*, int, double, int, double&, Split&, float*, float*);
template bool sweep<FloatCosts>(const Bins&, const bool*, int, double, int, double&, Split&, float*, float*);

}  // namespace mq::detail
