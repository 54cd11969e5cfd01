#pragma once
// The builder's box: lo/hi padded to 4 floats so growing and merging compile to a few SIMD min/max instructions.
// Lane 3 is unused (kept 0 for primitive boxes, +-inf for accumulators) and never read as a coordinate.
#include <algorithm>
#include <cstdint>

#include "meshquery/types.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {

/// 32 bytes: lo[4], hi[4]. Default: empty (lo = +inf, hi = -inf).
struct alignas(32) BuildBox {
  float lo[4] = {inf, inf, inf, inf};
  float hi[4] = {-inf, -inf, -inf, -inf};

  void grow(const BuildBox& b) {
    simd::store<4>(lo, simd::min<4>(simd::load<4>(lo), simd::load<4>(b.lo)));
    simd::store<4>(hi, simd::max<4>(simd::load<4>(hi), simd::load<4>(b.hi)));
  }
  /// Grows by the point p (4 floats, lane 3 ignored by readers).
  void grow_point(const float* p) {
    for (int k = 0; k < 4; ++k) {
      lo[k] = std::min(lo[k], p[k]);
      hi[k] = std::max(hi[k], p[k]);
    }
  }
  bool is_empty() const { return !(lo[0] <= hi[0] && lo[1] <= hi[1] && lo[2] <= hi[2]); }
  /// hi - lo on `axis`, in double (cannot overflow).
  double extent(int axis) const { return double(hi[axis]) - lo[axis]; }
  /// Half the surface area (the SAH only needs ratios), in double so that huge boxes cannot overflow. 0 if empty.
  double half_area() const {
    if (is_empty()) return 0.0;
    double ex = double(hi[0]) - lo[0], ey = double(hi[1]) - lo[1], ez = double(hi[2]) - lo[2];
    return ex * ey + ey * ez + ez * ex;
  }
  /// Half the surface area in float. Precondition: not empty, extents <= max_float_area_extent (no overflow).
  float half_area_float() const {
    const float ex = hi[0] - lo[0], ey = hi[1] - lo[1], ez = hi[2] - lo[2];
    return ex * ey + ey * ez + ez * ex;
  }
  /// Largest extent for which half_area_float cannot overflow (3 * 1e18^2 < FLT_MAX).
  static constexpr double max_float_area_extent = 1e18;
  Aabb to_aabb() const { return {{lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}}; }
};

}  // namespace mq::detail
