#pragma once
// The hierarchical generalized winding number on the W-wide BVH (Barill et al. 2018, "Fast Winding Numbers for
// Soups and Clouds"), with a rigorous error bound so that inside/outside is decided only when provably right.
//
// A cluster (child slot) whose bounding sphere is small as seen from p (radius <= rho_max x distance) contributes
// its second-order far-field expansion and the rigorous bound on that expansion's error
// (query/winding_number_moments.hpp); nearer clusters are opened, leaves summed exactly with the same per-triangle
// solid angle as the O(N) sum. Then, while the sum is not provably on one side of 1/2
// (| |w| - 1/2 | <= error bound + winding_margin), the accepted cluster with the largest bound is replaced by its
// children. If every cluster has been opened and it is still undecided, the exact O(N) sum decides.
#include <cstdint>

#include "meshquery/mesh.hpp"
#include "query/winding_number_moments.hpp"

namespace mq::detail {

/// Absolute allowance (on w) for the rounding differences between summation orders: an answer is trusted only
/// when | |w| - 1/2 | exceeds the error bound plus this.
inline constexpr double winding_margin = 1e-9;

/// A winding-number estimate: |exact - value| <= error (in winding-number units: steradians / 4 pi).
struct WindingEstimate {
  double value = 0.0;
  double error = 0.0;
  std::uint32_t far_clusters = 0;   ///< clusters summed by their expansion
  std::uint32_t near_triangles = 0; ///< triangles summed exactly
};

/// One pass with no refinement: every cluster within the opening criterion is opened (for tests of the bound).
/// Preconditions: moments computed for this tree; p finite; 0 < rho_max < 1.
template <int W>
WindingEstimate winding_number_estimate(std::span<const WideNode<W>> nodes, std::span<const TriangleBlock<W>> blocks,
                                        const WindingMoments& moments, Vec3 p, double rho_max);

/// The opening criterion contains() uses: clusters with radius < rho x distance are expanded (armadillo, uniform
/// and near-surface points: 0.3 .. 0.5 cost within 10% of each other).
inline constexpr double winding_rho = 0.4;

/// Inside (|w| > 1/2) decided hierarchically with refinement, starting from the opening criterion rho_max; falls back to winding_number(mesh, p) when the
/// bound never becomes decisive. Equal to `std::fabs(winding_number(mesh, p)) > 0.5` whenever the exact sum is
/// farther than winding_margin from +-1/2. Preconditions: as above; `mesh` is the tree's mesh.
template <int W>
bool winding_number_inside(std::span<const WideNode<W>> nodes, std::span<const TriangleBlock<W>> blocks,
                           const WindingMoments& moments, const Mesh& mesh, Vec3 p, double rho_max = winding_rho);

}  // namespace mq::detail
