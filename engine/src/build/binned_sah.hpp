#pragma once
// Binary BVH construction with the binned surface area heuristic.
// Wald 2007, "On fast Construction of SAH-based Bounding Volume Hierarchies"; Pharr, Jakob, Humphreys,
// "Physically Based Rendering" (4th ed.) 7.3 "Bounding Volume Hierarchies".
#include "build/binary_tree.hpp"
#include "build/prim_refs.hpp"

namespace mq::detail {

struct SahParams {
  int bins = 16;            ///< buckets per axis, 2..32
  int max_leaf_size = 8;    ///< 1..64; larger ranges are always split
  int block_width = 8;      ///< leaf cost counts ceil(n / block_width) triangle blocks
  double traversal_cost = 1.0;
  double intersection_cost = 1.0;  ///< per triangle block
};

/// Builds the binary tree over `input` (consumed: its references are partitioned in place and moved into the
/// result). Task-parallel through executor.hpp (call inside with_threads); the result is bitwise identical for any
/// thread count. Depth is bounded: below depth 64 every split is an object median split, so depth <= 64 + log2(n).
BinaryTree build_binned_sah(PrimRefs input, const SahParams& params);

}  // namespace mq::detail
