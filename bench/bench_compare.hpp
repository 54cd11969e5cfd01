#pragma once
// Query-by-query comparison of meshquery's answers with a reference's, on the same queries (never summed totals).
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "meshquery/types.hpp"

namespace mqb {

struct Comparison {
  std::size_t checked = 0;
  std::size_t mismatches = 0;
  std::string detail;  ///< the kinds of disagreement, e.g. "hit/miss 2, t 0, prim 1"
};

/// Closest hits: hit vs miss, t beyond rel_tol (relative) + abs_tol, or a different prim at a different t count
/// as mismatches; a different prim at the same t (a shared edge, a duplicate triangle) is listed as a tie.
Comparison compare_hits(std::span<const mq::Hit> a, std::span<const mq::Hit> b, float abs_tol);
/// Occlusion flags.
Comparison compare_occluded(std::span<const std::uint8_t> a, std::span<const std::uint8_t> b);
/// Closest points: distances differing by more than abs_tol + 1e-4 * distance are mismatches; a different prim
/// at the same distance (a shared vertex or edge is closest) is a tie.
Comparison compare_closest(std::span<const mq::ClosestPoint> a, std::span<const mq::ClosestPoint> b, float abs_tol);
/// Sorted pair lists: the size of the symmetric difference.
Comparison compare_pairs(const std::vector<mq::PrimPair>& a, const std::vector<mq::PrimPair>& b);

/// Every k-th element of `v`, at most `max_count` of them.
template <class T>
std::vector<T> strided_sample(std::span<const T> v, std::size_t max_count) {
  const std::size_t step = v.size() > max_count ? (v.size() + max_count - 1) / max_count : 1;
  std::vector<T> out;
  for (std::size_t i = 0; i < v.size(); i += step) out.push_back(v[i]);
  return out;
}

}  // namespace mqb
