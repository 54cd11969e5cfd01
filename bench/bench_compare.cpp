#include "bench_compare.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>

namespace mqb {

Comparison compare_hits(std::span<const mq::Hit> a, std::span<const mq::Hit> b, float abs_tol) {
  std::size_t hitmiss = 0, t_off = 0, prim = 0, ties = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].is_hit() != b[i].is_hit()) {
      ++hitmiss;
    } else if (a[i].is_hit()) {
      const bool same_t = std::fabs(a[i].t - b[i].t) <= abs_tol + 1e-4f * std::max(a[i].t, b[i].t);
      if (!same_t)
        ++(a[i].prim == b[i].prim ? t_off : prim);
      else if (a[i].prim != b[i].prim)
        ++ties;
    }
  }
  Comparison c;
  c.checked = a.size();
  c.mismatches = hitmiss + t_off + prim;
  c.detail = "hit/miss " + std::to_string(hitmiss) + ", t " + std::to_string(t_off) + ", prim " +
             std::to_string(prim) + ", same-t ties " + std::to_string(ties);
  return c;
}

Comparison compare_occluded(std::span<const std::uint8_t> a, std::span<const std::uint8_t> b) {
  Comparison c;
  c.checked = a.size();
  std::size_t only_a = 0, only_b = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if ((a[i] != 0) && (b[i] == 0)) ++only_a;
    if ((a[i] == 0) && (b[i] != 0)) ++only_b;
  }
  c.mismatches = only_a + only_b;
  c.detail = "occluded only in meshquery " + std::to_string(only_a) + ", only in reference " + std::to_string(only_b);
  return c;
}

Comparison compare_closest(std::span<const mq::ClosestPoint> a, std::span<const mq::ClosestPoint> b, float abs_tol) {
  std::size_t dist = 0, ties = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const bool same = std::fabs(a[i].distance - b[i].distance) <= abs_tol + 1e-4f * b[i].distance;
    if (!same)
      ++dist;
    else if (a[i].prim != b[i].prim)
      ++ties;
  }
  Comparison c;
  c.checked = a.size();
  c.mismatches = dist;
  c.detail = "distance " + std::to_string(dist) + ", other prim at same distance " + std::to_string(ties);
  return c;
}

Comparison compare_pairs(const std::vector<mq::PrimPair>& a, const std::vector<mq::PrimPair>& b) {
  std::vector<mq::PrimPair> only_a, only_b;
  std::set_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(only_a));
  std::set_difference(b.begin(), b.end(), a.begin(), a.end(), std::back_inserter(only_b));
  Comparison c;
  c.checked = std::max(a.size(), b.size());
  c.mismatches = only_a.size() + only_b.size();
  c.detail = std::to_string(a.size()) + " vs " + std::to_string(b.size()) + " pairs; only meshquery " +
             std::to_string(only_a.size()) + ", only reference " + std::to_string(only_b.size());
  return c;
}

}  // namespace mqb
