// Per-slot winding-number moments (query/winding_number_moments.hpp): computation and far-field evaluation.
#include "query/winding_number_moments.hpp"

#include <algorithm>
#include <cmath>

namespace mq::detail {

namespace {

constexpr int jk_index[3][3] = {{0, 3, 4}, {3, 1, 5}, {4, 5, 2}};

double component(DVec3 v, int i) { return i == 0 ? v.x : (i == 1 ? v.y : v.z); }

/// Adds one triangle (corners relative to the cluster centre) to m.
void add_triangle(ClusterMoments& m, DVec3 a, DVec3 b, DVec3 c) {
  const DVec3 n = cross(b - a, c - a) * 0.5;  // area x unit normal
  m.area += std::sqrt(dot(n, n));
  m.normal = m.normal + n;
  const DVec3 s = a + b + c;
  const DVec3 centroid = s * (1.0 / 3.0);
  double second[6];  // (1/12)(sum_v v v^T + s s^T): integral of u u^T over the triangle, divided by its area
  for (int j = 0; j < 3; ++j)
    for (int k = j; k < 3; ++k)
      second[jk_index[j][k]] = (component(a, j) * component(a, k) + component(b, j) * component(b, k) +
                                component(c, j) * component(c, k) + component(s, j) * component(s, k)) /
                               12.0;
  for (int i = 0; i < 3; ++i) {
    const double ni = component(n, i);
    for (int j = 0; j < 3; ++j) m.m1[i][j] += ni * component(centroid, j);
    for (int jk = 0; jk < 6; ++jk) m.m2[i][jk] += ni * second[jk];
  }
  m.radius = std::max({m.radius, std::sqrt(dot(a, a)), std::sqrt(dot(b, b)), std::sqrt(dot(c, c))});
}

/// Adds child moments `c` (about c.center) to m (about m.center): u' = u + delta, delta = c.center - m.center.
void add_translated(ClusterMoments& m, const ClusterMoments& c) {
  const DVec3 delta = c.center - m.center;
  m.area += c.area;
  m.normal = m.normal + c.normal;
  for (int i = 0; i < 3; ++i) {
    const double ni = component(c.normal, i);
    for (int j = 0; j < 3; ++j) m.m1[i][j] += c.m1[i][j] + ni * component(delta, j);
    for (int j = 0; j < 3; ++j)
      for (int k = j; k < 3; ++k)
        m.m2[i][jk_index[j][k]] += c.m2[i][jk_index[j][k]] + c.m1[i][j] * component(delta, k) +
                                   c.m1[i][k] * component(delta, j) + ni * component(delta, j) * component(delta, k);
  }
}

/// The farthest corner of box [lo, hi] from p.
double farthest_corner(DVec3 p, DVec3 lo, DVec3 hi) {
  const double dx = std::max(std::fabs(lo.x - p.x), std::fabs(hi.x - p.x));
  const double dy = std::max(std::fabs(lo.y - p.y), std::fabs(hi.y - p.y));
  const double dz = std::max(std::fabs(lo.z - p.z), std::fabs(hi.z - p.z));
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

template <int W>
struct MomentBuilder {
  std::span<const WideNode<W>> nodes;
  std::span<const TriangleBlock<W>> blocks;
  WindingMoments& out;

  /// The moments of the subtree `ref` about `center` (recursion depth = tree depth, bounded by the builder and
  /// by the loader's validation).
  ClusterMoments subtree(std::uint32_t ref, DVec3 center) {
    ClusterMoments m;
    m.center = center;
    if (ChildRef::is_leaf(ref)) {
      const std::uint32_t first = ChildRef::first_block(ref), count = ChildRef::block_count(ref);
      for (std::uint32_t b = first; b < first + count; ++b) {
        const TriangleBlock<W>& t = blocks[b];
        for (int l = 0; l < W; ++l) {
          if (t.prim[l] == 0xFFFFFFFFu) continue;
          add_triangle(m, DVec3(t.v0_x[l], t.v0_y[l], t.v0_z[l]) - center,
                       DVec3(t.v1_x[l], t.v1_y[l], t.v1_z[l]) - center, DVec3(t.v2_x[l], t.v2_y[l], t.v2_z[l]) - center);
        }
      }
      return m;
    }
    const std::uint32_t index = ChildRef::node_index(ref);
    const WideNode<W>& node = nodes[index];
    for (int l = 0; l < W; ++l) {
      if (ChildRef::is_empty(node.child[l])) continue;
      const DVec3 lo(node.lo_x[l], node.lo_y[l], node.lo_z[l]), hi(node.hi_x[l], node.hi_y[l], node.hi_z[l]);
      const ClusterMoments c = subtree(node.child[l], (lo + hi) * 0.5);
      out.slots[std::size_t(index) * W + l] = c;
      add_translated(m, c);
      // Both bounds contain every point of the child's triangles.
      const DVec3 d = c.center - center;
      m.radius = std::max(m.radius, std::min(std::sqrt(dot(d, d)) + c.radius, farthest_corner(center, lo, hi)));
    }
    return m;
  }
};

}  // namespace

template <int W>
WindingMoments compute_winding_moments(std::span<const WideNode<W>> nodes, std::span<const TriangleBlock<W>> blocks) {
  WindingMoments out;
  if (nodes.empty()) return out;
  out.slots.resize(nodes.size() * W);
  MomentBuilder<W>{nodes, blocks, out}.subtree(ChildRef::make_inner(0), DVec3{});
  return out;
}

template WindingMoments compute_winding_moments<4>(std::span<const WideNode<4>>, std::span<const TriangleBlock<4>>);
template WindingMoments compute_winding_moments<8>(std::span<const WideNode<8>>, std::span<const TriangleBlock<8>>);

FarField far_field(const ClusterMoments& m, DVec3 p) {
  const DVec3 y = m.center - p;
  const double d2 = dot(y, y), d = std::sqrt(d2);
  const double i3 = 1.0 / (d2 * d), i5 = i3 / d2, i7 = i5 / d2;
  const double yv[3] = {y.x, y.y, y.z};
  // Order 0: N . f(y).
  double omega = dot(m.normal, y) * i3;
  // Order 1: sum_ij M1_ij (delta_ij / d^3 - 3 y_i y_j / d^5).
  double trace1 = 0.0, quad1 = 0.0;
  for (int i = 0; i < 3; ++i) {
    trace1 += m.m1[i][i];
    for (int j = 0; j < 3; ++j) quad1 += yv[i] * m.m1[i][j] * yv[j];
  }
  omega += trace1 * i3 - 3.0 * quad1 * i5;
  // Order 2: 1/2 sum_ijk M2_ijk (-3 (delta_ij y_k + delta_ik y_j + delta_jk y_i) / d^5 + 15 y_i y_j y_k / d^7).
  double ty = 0.0, qy = 0.0, cubic = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double* s = m.m2[i];
    for (int k = 0; k < 3; ++k) ty += s[jk_index[i][k]] * yv[k];  // t_k = sum_i M2_iik
    qy += (s[0] + s[1] + s[2]) * yv[i];                             // q_i = sum_j M2_ijj
    const double yMy = s[0] * y.x * y.x + s[1] * y.y * y.y + s[2] * y.z * y.z +
                       2.0 * (s[3] * y.x * y.y + s[4] * y.x * y.z + s[5] * y.y * y.z);
    cubic += yv[i] * yMy;
  }
  omega += 0.5 * (-3.0 * (2.0 * ty + qy) * i5 + 15.0 * cubic * i7);
  // Truncation bound, plus a generous allowance for the rounding of the moments and of this evaluation.
  const double per_area = m.area / d2;
  return {omega, per_area * (far_field_error_factor(m.radius / d) + 1e-10)};
}

}  // namespace mq::detail
