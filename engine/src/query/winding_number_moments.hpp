#pragma once
// Far-field data for the hierarchical winding number (Barill, Dickson, Schmidt, Levin, Jacobson 2018, "Fast
// Winding Numbers for Soups and Clouds"): for every child slot of every wide node, the Taylor moments of the
// solid-angle integrand of the triangles below it, up to second order, plus what a rigorous error bound needs.
//
// The solid angle of a surface S seen from p is  Omega(p) = sum over triangles of  integral of n . f(x - p) dA,
// f(y) = y / |y|^3. With x = c + u around a cluster centre c and y0 = c - p, the Taylor expansion of f in u gives
//   Omega ~ N . f(y0) + sum_ij M1_ij d_j f_i(y0) + 1/2 sum_ijk M2_ijk d_j d_k f_i(y0)
// with the moments N_i = sum A n_i, M1_ij = sum integral n_i u_j dA, M2_ijk = sum integral n_i u_j u_k dA
// (exact for flat triangles: integral u u^T dA = A/12 (sum_v v v^T + s s^T), v the corners - c, s their sum).
#include <cstdint>
#include <span>
#include <vector>

#include "bvh/triangle_block.hpp"
#include "bvh/wide_node.hpp"
#include "math/dvec3.hpp"

namespace mq::detail {

/// The moments of one cluster (the triangles under one child slot), about `center`. 280 bytes.
struct ClusterMoments {
  DVec3 center;          ///< expansion centre: the centre of the slot's box
  double radius = 0.0;   ///< every point of every triangle of the cluster is within `radius` of center
  double area = 0.0;     ///< sum of the (unsigned) triangle areas
  DVec3 normal;          ///< N: sum of area x unit normal (order 0)
  double m1[3][3] = {};  ///< M1[i][j] (order 1)
  double m2[3][6] = {};  ///< M2[i][jk], jk in xx yy zz xy xz yz (order 2, symmetric in j, k)
};

/// Moments of every child slot: slots[node * W + lane] (empty lanes hold zeros).
struct WindingMoments {
  std::vector<ClusterMoments> slots;
};

/// Computes the moments of every slot of the tree bottom-up (children's moments translated to the parent's
/// centre; radii conservative). Leaf triangles are read from the blocks (their corners are the mesh's).
/// Precondition: a valid tree (built, or loaded and validated). O(triangles + nodes x W).
template <int W>
WindingMoments compute_winding_moments(std::span<const WideNode<W>> nodes, std::span<const TriangleBlock<W>> blocks);

/// The second-order far-field solid angle of cluster m seen from p, and a rigorous bound on its error (both in
/// steradians). Precondition: |center - p| > radius.
struct FarField {
  double omega;
  double error;
};
FarField far_field(const ClusterMoments& m, DVec3 p);

/// The bound on |exact - expansion| per unit area times d^2, for rho = radius / distance < 1: the Taylor
/// remainder of orders >= 3. With G = 1/|y|, f = -grad G, and the degree-k term of G's expansion a solid
/// harmonic |u|^k P_k(cos) / d^(k+1) whose gradient is at most sqrt(k(k+1)) |u|^(k-1) / d^(k+1) (Legendre:
/// k^2 P_k^2 + (1 - t^2) P_k'^2 <= k(k+1)), the remainder is at most sum_{k>=4} (k + 1/2) rho^(k-1) / d^2
/// = rho^3 (4.5 / (1 - rho) + rho / (1 - rho)^2) / d^2.
inline double far_field_error_factor(double rho) {
  const double q = 1.0 - rho;
  return rho * rho * rho * (4.5 / q + rho / (q * q));
}

}  // namespace mq::detail
