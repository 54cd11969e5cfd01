#pragma once
// Builds the KD-tree arrays: SAH split planes over the triangles' bounds clipped to each node (exact per-node
// bounds), triangles referenced from every leaf they overlap, and a duplication budget that keeps memory bounded.
#include <cstdint>
#include <vector>

#include "kdtree/kd_node.hpp"
#include "meshquery/build.hpp"
#include "meshquery/mesh.hpp"

namespace mq::detail {

/// The KD-tree's SAH constants, relative to BuildOptions::traversal_cost / intersection_cost. Wald and Havran 2006
/// ("On building fast kd-trees for ray tracing, and on doing that in O(N log N)") use K_T = 15, K_I = 20 and a 20%
/// bonus for cutting off empty space; we keep their ratios.
struct KdCosts {
  double traversal = 0.75;   ///< cost of one inner-node step
  double intersection = 1.0;  ///< cost of one ray/triangle test
  double empty_bonus = 0.2;   ///< cost reduction when one side of the split holds no triangle
  static KdCosts from(const BuildOptions& options) {
    return {0.75 * options.traversal_cost, 1.0 * options.intersection_cost, 0.2};
  }
};

/// Total triangle references in leaves are at most kd_duplication_budget x (finite triangles): the builder stops
/// splitting (makes leaves) where a split would exceed its subtree's share of the budget (each split hands its spare
/// budget to the children in proportion to their sizes, so the result does not depend on build order). Embree
/// allows 1.2x for its spatial splits; a KD-tree needs more: measured SAH cost, 100k-triangle sphere, 1.5x -> 230,
/// 2.0x -> 111 (100k soup: 280 -> 212), so we take 2.0x, the top of the 1.2-2x range the issue allows.
inline constexpr double kd_duplication_budget = 2.0;

/// The maximum depth for n triangles: 8 + 1.3 log2(n) (pbrt-v3's rule), at most 60.
int kd_max_depth(std::uint64_t n);

struct KdBuildResult {
  std::vector<KdNode> nodes;
  std::vector<std::uint32_t> prim_indices;
  Aabb bounds;
};

/// Builds the tree for the finite triangles of `mesh` (non-finite ones are left out and never poison a box).
/// Deterministic: bitwise identical output for any thread count. Throws mq::Error when the tree would exceed the
/// node layout's 2^30 node limit.
KdBuildResult build_kdtree(const Mesh& mesh, const BuildOptions& options);

}  // namespace mq::detail
