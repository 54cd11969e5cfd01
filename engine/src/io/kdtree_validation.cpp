#include "io/kdtree_validation.hpp"

#include <algorithm>
#include <vector>

#include "kdtree/kd_clip.hpp"
#include "kdtree/kd_sah.hpp"

namespace mq::detail {
namespace {

class CoverageCheck {
 public:
  CoverageCheck(const Mesh& mesh, const KdTreeArrays& arrays, const std::string& name)
      : mesh_(mesh), arrays_(arrays), name_(name), stamp_(mesh.triangle_count(), 0) {}

  void run() {
    std::vector<KdRef> refs;
    for (std::size_t p = 0; p < mesh_.triangle_count(); ++p) {
      if (!mesh_.is_finite_triangle(p)) continue;
      const Triangle t = mesh_.triangle(p);
      KdRef r;
      r.box.grow(t.v0), r.box.grow(t.v1), r.box.grow(t.v2);
      r.prim = static_cast<std::uint32_t>(p);
      refs.push_back(r);
    }
    visit(0, arrays_.bounds, std::move(refs));
  }

 private:
  // The references reaching node `n` (cell `box`), as the builder would have partitioned them.
  void visit(std::uint32_t n, const Aabb& box, std::vector<KdRef> refs) {
    const KdNode& node = arrays_.nodes[n];
    if (node.is_leaf()) return check_leaf(n, node, refs);
    const int axis = node.axis();
    const float s = node.split();
    Aabb below_box = box, above_box = box;
    if (axis == 0) below_box.hi.x = above_box.lo.x = s;
    if (axis == 1) below_box.hi.y = above_box.lo.y = s;
    if (axis == 2) below_box.hi.z = above_box.lo.z = s;
    std::vector<KdRef> below, above;
    for (const KdRef& r : refs) {
      const bool in_below = kd_goes_below(r.box, axis, s);
      const bool in_above = kd_goes_above(r.box, axis, s);
      if (in_below && in_above) {
        const Triangle t = mesh_.triangle(r.prim);
        below.push_back({clipped(t, r.box, below_box), r.prim});
        above.push_back({clipped(t, r.box, above_box), r.prim});
      } else if (in_below) {
        below.push_back(r);
      } else {
        above.push_back(r);
      }
    }
    std::vector<KdRef>().swap(refs);
    visit(n + 1, below_box, std::move(below));
    visit(node.above_child(), above_box, std::move(above));
  }

  // The builder's bounds of a crossing reference inside a child cell, with its fallback when rounding leaves no
  // polygon.
  static Aabb clipped(const Triangle& t, const Aabb& ref, const Aabb& cell) {
    Aabb b = clip_triangle_to_box(t, cell);
    if (!b.is_empty()) return b;
    b.lo = {std::max(ref.lo.x, cell.lo.x), std::max(ref.lo.y, cell.lo.y), std::max(ref.lo.z, cell.lo.z)};
    b.hi = {std::min(ref.hi.x, cell.hi.x), std::min(ref.hi.y, cell.hi.y), std::min(ref.hi.z, cell.hi.z)};
    return b;
  }

  void check_leaf(std::uint32_t n, const KdNode& leaf, const std::vector<KdRef>& refs) {
    ++generation_;
    const auto listed = arrays_.prim_indices.subspan(leaf.first(), leaf.count());
    for (std::uint32_t p : listed) stamp_[p] = generation_;
    for (const KdRef& r : refs)
      if (stamp_[r.prim] != generation_)
        throw Error(name_ + ": invalid KD-tree: leaf node " + std::to_string(n) + " does not list triangle " +
                    std::to_string(r.prim) + ", which overlaps its cell");
  }

  const Mesh& mesh_;
  const KdTreeArrays& arrays_;
  const std::string& name_;
  std::vector<std::uint32_t> stamp_;  // stamp_[p] == generation_: p is listed by the current leaf
  std::uint32_t generation_ = 0;
};

}  // namespace

void validate_kdtree_coverage(const Mesh& mesh, const KdTreeArrays& arrays, const std::string& name) {
  if (arrays.nodes.empty()) return;
  CoverageCheck(mesh, arrays, name).run();
}

}  // namespace mq::detail
