#pragma once
// Morton (Z-order) codes of the references' centroids, and the references sorted by them: the input of fast
// builds (BuildQuality::fast), which split a sorted range where its codes' highest differing bit flips
// (Lauterbach et al. 2009, "Fast BVH Construction on GPUs"; Karras 2012, "Maximizing Parallelism in the
// Construction of BVHs, Octrees, and k-d Trees").
#include <cstddef>
#include <cstdint>
#include <vector>

#include "build/prim_refs.hpp"

namespace mq::detail {

/// The 30-bit Morton code of a centroid: 10 bits per axis of its position in `cbox` (x in the lowest bit of each
/// triple). A flat or overflowing axis contributes zeros.
std::uint32_t morton_code(const PrimRef& ref, const BuildBox& cbox);

/// Sorts refs by morton_code (stable: equal codes keep their order, so a deterministic input gives a deterministic
/// order for any thread count) and returns the codes in the new order. The sorted references replace `refs`'
/// storage (one gather into a new array, no copy back).
std::vector<std::uint32_t> sort_by_morton(LargeVector<PrimRef>& refs, const BuildBox& cbox);

/// Where the sorted range [begin, end) (end - begin >= 2) splits: the first index whose code has the range's highest
/// differing bit set; the middle when all its codes are equal.
std::size_t morton_split(const std::uint32_t* codes, std::size_t begin, std::size_t end);

}  // namespace mq::detail
