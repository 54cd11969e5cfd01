// Hierarchical winding number on the W-wide BVH (query/winding_number_tree.hpp) and BvhScene<W>::contains.
#include "query/winding_number_tree.hpp"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <numbers>
#include <vector>

#include "bvh/bvh_scene.hpp"
#include "query/winding_number.hpp"

namespace mq::detail {

namespace {

constexpr double inv_4pi = 0.25 / std::numbers::pi;

/// The running sum: exact near-field triangles plus expanded far clusters, the latter kept in a max-heap by error
/// bound so the worst can be opened when the answer is not yet decided.
template <int W>
class WindingSum {
 public:
  WindingSum(std::span<const WideNode<W>> nodes, std::span<const TriangleBlock<W>> blocks,
             const WindingMoments& moments, Vec3 p, double rho_max, bool keep_far)
      : nodes_(nodes), blocks_(blocks), moments_(moments), p_(p), pd_(p), rho_(rho_max), keep_far_(keep_far) {}

  /// Adds the subtree of inner node `index`: far slots expanded, near leaves exact, near inner nodes opened.
  void open(std::uint32_t index) {
    stack_.push_back(index);
    while (!stack_.empty()) {
      const std::uint32_t n = stack_.back();
      stack_.pop_back();
      const WideNode<W>& node = nodes_[n];
      for (int l = 0; l < W; ++l)
        if (!ChildRef::is_empty(node.child[l])) add_slot(node.child[l], std::size_t(n) * W + l);
    }
  }

  /// Replaces the far cluster with the largest bound by its children; false when none is left.
  bool refine() {
    if (heap_.empty()) return false;
    if (!heaped_) {  // most queries are decided at once: order the far clusters only when needed
      std::make_heap(heap_.begin(), heap_.end(), by_error);
      heaped_ = true;
    }
    std::pop_heap(heap_.begin(), heap_.end(), by_error);
    const Far f = heap_.back();
    heap_.pop_back();
    omega_ -= f.omega;
    error_ -= f.error;
    --far_clusters_;
    if (ChildRef::is_leaf(f.ref))
      add_leaf(f.ref);
    else
      open(ChildRef::node_index(f.ref));
    return true;
  }

  /// True when |w| is provably above (inside = true) or below (false) 1/2.
  bool decided(bool& inside) const {
    const double w = std::fabs(omega_ * inv_4pi), e = std::max(0.0, error_) * inv_4pi + winding_margin;
    inside = w > 0.5;
    return w > 0.5 + e || w < 0.5 - e;
  }

  WindingEstimate estimate() const {
    return {omega_ * inv_4pi, std::max(0.0, error_) * inv_4pi + winding_margin, far_clusters_, near_triangles_};
  }

 private:
  struct Far {
    double error, omega;
    std::uint32_t ref;
  };
  static bool by_error(const Far& a, const Far& b) { return a.error < b.error; }

  void add_slot(std::uint32_t ref, std::size_t slot) {
    const ClusterMoments& m = moments_.slots[slot];
    const DVec3 y = m.center - pd_;
    if (m.radius < rho_ * std::sqrt(dot(y, y))) {  // far: radius / distance < rho_max < 1
      const FarField f = far_field(m, pd_);
      omega_ += f.omega;
      error_ += f.error;
      ++far_clusters_;
      if (keep_far_) {
        heap_.push_back({f.error, f.omega, ref});
        if (heaped_) std::push_heap(heap_.begin(), heap_.end(), by_error);
      }
    } else if (ChildRef::is_leaf(ref)) {
      add_leaf(ref);
    } else {
      stack_.push_back(ChildRef::node_index(ref));
    }
  }

  /// Exact solid angles of a leaf's triangles (the O(N) sum's own per-triangle formula).
  void add_leaf(std::uint32_t ref) {
    const std::uint32_t first = ChildRef::first_block(ref), count = ChildRef::block_count(ref);
    for (std::uint32_t b = first; b < first + count; ++b) {
      const TriangleBlock<W>& t = blocks_[b];
      for (int l = 0; l < W; ++l) {
        if (t.prim[l] == invalid_prim) continue;
        const Triangle tri{{t.v0_x[l], t.v0_y[l], t.v0_z[l]}, {t.v1_x[l], t.v1_y[l], t.v1_z[l]},
                           {t.v2_x[l], t.v2_y[l], t.v2_z[l]}};
        omega_ += solid_angle(p_, tri);
        ++near_triangles_;
      }
    }
  }

  std::span<const WideNode<W>> nodes_;
  std::span<const TriangleBlock<W>> blocks_;
  const WindingMoments& moments_;
  Vec3 p_;
  DVec3 pd_;
  double rho_;
  bool keep_far_;
  bool heaped_ = false;
  double omega_ = 0.0, error_ = 0.0;
  std::uint32_t far_clusters_ = 0, near_triangles_ = 0;
  std::vector<std::uint32_t> stack_;
  std::vector<Far> heap_;
};

}  // namespace

template <int W>
WindingEstimate winding_number_estimate(std::span<const WideNode<W>> nodes, std::span<const TriangleBlock<W>> blocks,
                                        const WindingMoments& moments, Vec3 p, double rho_max) {
  if (nodes.empty()) return {};
  WindingSum<W> sum(nodes, blocks, moments, p, rho_max, false);
  sum.open(0);
  return sum.estimate();
}

template <int W>
bool winding_number_inside(std::span<const WideNode<W>> nodes, std::span<const TriangleBlock<W>> blocks,
                           const WindingMoments& moments, const Mesh& mesh, Vec3 p, double rho_max) {
  if (nodes.empty()) return false;  // no finite triangle: w = 0
  WindingSum<W> sum(nodes, blocks, moments, p, rho_max, true);
  sum.open(0);
  bool inside = false;
  while (!sum.decided(inside))
    if (!sum.refine()) return std::fabs(winding_number(mesh, p)) > 0.5;  // within the margin of 1/2
  return inside;
}

template <int W>
const WindingMoments& BvhScene<W>::winding_moments() const {
  std::call_once(moments_once_, [&] {
    moments_ = std::make_shared<const WindingMoments>(compute_winding_moments<W>(arrays_.nodes, arrays_.blocks));
  });
  return *moments_;
}

template <int W>
bool BvhScene<W>::contains(Vec3 p) const {
  if (arrays_.nodes.empty() || !is_finite(p)) return false;
  return winding_number_inside<W>(arrays_.nodes, arrays_.blocks, winding_moments(), mesh(), p);
}

template WindingEstimate winding_number_estimate<4>(std::span<const WideNode<4>>, std::span<const TriangleBlock<4>>,
                                                    const WindingMoments&, Vec3, double);
template WindingEstimate winding_number_estimate<8>(std::span<const WideNode<8>>, std::span<const TriangleBlock<8>>,
                                                    const WindingMoments&, Vec3, double);
template bool winding_number_inside<4>(std::span<const WideNode<4>>, std::span<const TriangleBlock<4>>,
                                       const WindingMoments&, const Mesh&, Vec3, double);
template bool winding_number_inside<8>(std::span<const WideNode<8>>, std::span<const TriangleBlock<8>>,
                                       const WindingMoments&, const Mesh&, Vec3, double);
template const WindingMoments& BvhScene<4>::winding_moments() const;
template const WindingMoments& BvhScene<8>::winding_moments() const;
template bool BvhScene<4>::contains(Vec3) const;
template bool BvhScene<8>::contains(Vec3) const;

}  // namespace mq::detail
