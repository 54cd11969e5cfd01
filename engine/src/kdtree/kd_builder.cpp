// KD-tree construction: recursive SAH splitting over exact clipped bounds (Havran 2000, "Heuristic Ray Shooting
// Algorithms", and Wald, Havran 2006 "On building fast kd-trees for ray tracing"),
// a per-subtree duplication budget and task-parallel recursion. Nodes of at most 256 references evaluate every
// candidate plane (event sweep); larger nodes use options.bins binned planes. Measured on a 100k-triangle sphere
// (SAH cost of the tree): binned everywhere 132, sweep <= 256 refs 113, sweep <= 2048 refs 108 at 2x build time.
#include "kdtree/kd_builder.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "build/executor.hpp"
#include "kdtree/kd_clip.hpp"
#include "kdtree/kd_events.hpp"
#include "kdtree/kd_sah.hpp"

namespace mq::detail {

int kd_max_depth(std::uint64_t n) {
  if (n <= 1) return 8;
  return std::min(60, static_cast<int>(std::lround(8.0 + 1.3 * std::log2(static_cast<double>(n)))));
}

namespace {

// Subtrees at least this large build their two children as separate tasks (then relocate them into place).
// The layout does not depend on it, so the tree is the same for any thread count.
constexpr std::size_t parallel_min_refs = 8192;
// Nodes up to this size evaluate every candidate plane (event sweep); larger ones use binned planes.
constexpr std::size_t exact_max_refs = 256;

// A depth-first node array and its leaves' prim ids; an inner node's above-child index is relative to `nodes`.
struct Subtree {
  std::vector<KdNode> nodes;
  std::vector<std::uint32_t> prims;
};

struct NodeTask {
  Aabb box;
  std::vector<KdRef> refs;
  KdEvents events;  // sorted bounds of refs, kept for nodes of at most exact_max_refs references (else empty)
  int depth = 0;
  std::uint64_t budget = 0;  // at most this many references in the leaves of this subtree
  int bad_refines = 0;
};

class KdBuilder {
 public:
  KdBuilder(const Mesh& mesh, const BuildOptions& options, std::uint64_t prims)
      : mesh_(mesh), costs_(KdCosts::from(options)), bins_(options.bins), max_leaf_(options.max_leaf_size),
        max_depth_(kd_max_depth(prims)) {}

  void build(NodeTask task, Subtree& out) const;

 private:
  void make_leaf(const NodeTask& task, Subtree& out) const;
  // Splits task.refs into the two children (consuming them), re-clipping the references that cross the plane.
  void partition(NodeTask& task, const KdSplit& split, NodeTask& below, NodeTask& above) const;
  static void append(Subtree& out, Subtree&& part);

  const Mesh& mesh_;
  KdCosts costs_;
  int bins_;
  int max_leaf_;
  int max_depth_;
};

void KdBuilder::make_leaf(const NodeTask& task, Subtree& out) const {
  if (out.prims.size() + task.refs.size() > 0xFFFFFFFFull || task.refs.size() > KdNode::max_index)
    throw Error("kdtree: too many triangle references for 32-bit leaf offsets");
  out.nodes.push_back(KdNode::make_leaf(static_cast<std::uint32_t>(out.prims.size()),
                                        static_cast<std::uint32_t>(task.refs.size())));
  for (const KdRef& r : task.refs) out.prims.push_back(r.prim);
}

void KdBuilder::partition(NodeTask& task, const KdSplit& split, NodeTask& below, NodeTask& above) const {
  const int axis = split.axis;
  below.box = above.box = task.box;
  if (axis == 0) below.box.hi.x = above.box.lo.x = split.split;
  if (axis == 1) below.box.hi.y = above.box.lo.y = split.split;
  if (axis == 2) below.box.hi.z = above.box.lo.z = split.split;
  below.refs.reserve(split.below);
  above.refs.reserve(split.above);
  // With sorted events: where each reference went, so the children's events follow from the parent's.
  const bool events = !task.events.empty();
  KdSides sides;
  if (events) {
    sides.side.resize(task.refs.size());
    sides.below_index.resize(task.refs.size());
    sides.above_index.resize(task.refs.size());
  }
  for (std::size_t i = 0; i < task.refs.size(); ++i) {
    const KdRef& r = task.refs[i];
    const bool in_below = kd_goes_below(r.box, axis, split.split);
    const bool in_above = kd_goes_above(r.box, axis, split.split);
    if (events) {
      sides.side[i] = in_below && in_above ? 2 : in_below ? 0 : 1;
      sides.below_index[i] = static_cast<std::uint32_t>(below.refs.size());
      sides.above_index[i] = static_cast<std::uint32_t>(above.refs.size());
    }
    if (in_below && in_above) {
      // Crossing the plane: exact bounds of the triangle inside each child. When rounding leaves no
      // polygon, fall back to the conservative box of the reference within the child.
      const Triangle t = mesh_.triangle(r.prim);
      for (NodeTask* child : {&below, &above}) {
        Aabb b = clip_triangle_to_box(t, child->box);
        if (b.is_empty()) {
          b.lo = {std::max(r.box.lo.x, child->box.lo.x), std::max(r.box.lo.y, child->box.lo.y),
                  std::max(r.box.lo.z, child->box.lo.z)};
          b.hi = {std::min(r.box.hi.x, child->box.hi.x), std::min(r.box.hi.y, child->box.hi.y),
                  std::min(r.box.hi.z, child->box.hi.z)};
        }
        child->refs.push_back({b, r.prim});
      }
    } else if (in_below) {
      below.refs.push_back(r);
    } else {
      above.refs.push_back(r);
    }
  }
  std::vector<KdRef>().swap(task.refs);
  if (below.refs.size() != split.below || above.refs.size() != split.above)
    throw Error("kdtree: internal error: split counts disagree with the partition");
  if (events) {
    split_kd_events(task.events, sides, below.refs, above.refs, below.events, above.events);
    task.events = KdEvents{};
  }
  // Share the spare budget in proportion to the children's sizes (integer arithmetic: deterministic).
  const std::uint64_t used = below.refs.size() + above.refs.size();
  const std::uint64_t spare = task.budget > used ? task.budget - used : 0;
  below.budget = below.refs.size() + (used > 0 ? spare * below.refs.size() / used : 0);
  above.budget = task.budget > below.budget ? task.budget - below.budget : above.refs.size();
  above.budget = std::max<std::uint64_t>(above.budget, above.refs.size());
  below.depth = above.depth = task.depth + 1;
  below.bad_refines = above.bad_refines = task.bad_refines;
}

void KdBuilder::append(Subtree& out, Subtree&& part) {
  const std::uint64_t node_base = out.nodes.size(), prim_base = out.prims.size();
  if (node_base + part.nodes.size() > KdNode::max_index)
    throw Error("kdtree: more than 2^30 nodes; the node layout cannot index them");
  if (prim_base + part.prims.size() > 0xFFFFFFFFull)
    throw Error("kdtree: too many triangle references for 32-bit leaf offsets");
  for (const KdNode& n : part.nodes) {
    if (n.is_leaf())
      out.nodes.push_back(KdNode::make_leaf(n.first() + static_cast<std::uint32_t>(prim_base), n.count()));
    else
      out.nodes.push_back(
          KdNode::make_inner(n.axis(), n.split(), n.above_child() + static_cast<std::uint32_t>(node_base)));
  }
  out.prims.insert(out.prims.end(), part.prims.begin(), part.prims.end());
}

void KdBuilder::build(NodeTask task, Subtree& out) const {
  const std::uint64_t n = task.refs.size();
  if (n <= 1 || task.depth >= max_depth_) return make_leaf(task, out);
  const bool exact = n <= exact_max_refs;
  if (exact && task.events.empty()) make_kd_events(task.refs, task.events);  // once per exact subtree: then kept
  const KdSplit split = exact ? find_kd_split_sorted(task.box, n, task.events, costs_, task.budget)
                              : find_kd_split(task.box, task.refs, bins_, costs_, task.budget);
  if (split.axis < 0) return make_leaf(task, out);
  // pbrt-v3's termination: a split costlier than the leaf is tolerated a few times on a path (it may enable good
  // splits below), but not for small nodes.
  const double leaf_cost = costs_.intersection * static_cast<double>(n);
  if (split.cost >= leaf_cost) {
    if (n <= static_cast<std::uint64_t>(max_leaf_) || task.bad_refines >= 2 ||
        (split.cost > 4.0 * leaf_cost && n < 16))
      return make_leaf(task, out);
    ++task.bad_refines;
  }
  NodeTask below, above;
  partition(task, split, below, above);

  const std::size_t self = out.nodes.size();
  if (self >= KdNode::max_index) throw Error("kdtree: more than 2^30 nodes; the node layout cannot index them");
  out.nodes.push_back({});
  if (n >= parallel_min_refs) {
    Subtree sb, sa;
    parallel_invoke([&] { build(std::move(below), sb); }, [&] { build(std::move(above), sa); });
    append(out, std::move(sb));
    const std::size_t above_index = out.nodes.size();
    // `sa` was built with indices relative to itself; append relocates them.
    append(out, std::move(sa));
    out.nodes[self] = KdNode::make_inner(split.axis, split.split, static_cast<std::uint32_t>(above_index));
  } else {
    build(std::move(below), out);
    const std::size_t above_index = out.nodes.size();
    if (above_index > KdNode::max_index) throw Error("kdtree: more than 2^30 nodes; the node layout cannot index them");
    build(std::move(above), out);
    out.nodes[self] = KdNode::make_inner(split.axis, split.split, static_cast<std::uint32_t>(above_index));
  }
}

}  // namespace

KdBuildResult build_kdtree(const Mesh& mesh, const BuildOptions& options) {
  NodeTask root;
  for (std::size_t i = 0; i < mesh.triangle_count(); ++i) {
    if (!mesh.is_finite_triangle(i)) continue;
    const Triangle t = mesh.triangle(i);
    KdRef r;
    r.box.grow(t.v0);
    r.box.grow(t.v1);
    r.box.grow(t.v2);
    r.prim = static_cast<std::uint32_t>(i);
    root.box.grow(r.box);
    root.refs.push_back(r);
  }
  KdBuildResult result;
  if (root.refs.empty()) return result;
  result.bounds = root.box;
  const std::uint64_t n = root.refs.size();
  root.budget = std::max<std::uint64_t>(n, static_cast<std::uint64_t>(kd_duplication_budget * static_cast<double>(n)));
  root.budget = std::min<std::uint64_t>(root.budget, 0xFFFFFFFFull);
  const KdBuilder builder(mesh, options, n);
  Subtree tree;
  with_threads(options.threads, [&] { builder.build(std::move(root), tree); });
  result.nodes = std::move(tree.nodes);
  result.prim_indices = std::move(tree.prims);
  return result;
}

}  // namespace mq::detail
