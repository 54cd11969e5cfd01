// KdTreeScene: building into owned arrays, statistics, and the factory.
#include "kdtree/kdtree_scene.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "kdtree/kd_builder.hpp"
#include "kdtree/kd_sah.hpp"

namespace mq::detail {

KdTreeScene::KdTreeScene(Mesh mesh, KdTreeArrays arrays) : SceneImpl(std::move(mesh)), arrays_(std::move(arrays)) {
  const auto fail = [](const std::string& what) { throw Error("kdtree: invalid tree: " + what); };
  const auto& nodes = arrays_.nodes;
  const auto& prims = arrays_.prim_indices;
  if (nodes.empty()) {
    if (!prims.empty()) fail("triangle references without nodes");
    return;
  }
  if (!is_finite(arrays_.bounds.lo) || !is_finite(arrays_.bounds.hi) || arrays_.bounds.is_empty())
    fail("root bounds are empty or not finite");
  if (nodes.size() > KdNode::max_index) fail("more than 2^30 nodes");
  // Children always follow their parent (below = i + 1, above > i + 1), so one forward pass bounds every depth.
  std::vector<std::uint8_t> depth(nodes.size(), 0);
  depth[0] = 1;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const KdNode& n = nodes[i];
    if (depth[i] == 0) fail("node " + std::to_string(i) + " is not reachable");
    if (n.is_leaf()) {
      if (std::uint64_t(n.first()) + n.count() > prims.size()) fail("leaf " + std::to_string(i) + " out of range");
      continue;
    }
    const std::uint64_t above = n.above_child();
    if (above <= i + 1 || above >= nodes.size()) fail("node " + std::to_string(i) + " has a bad child index");
    if (!std::isfinite(n.split())) fail("node " + std::to_string(i) + " has a non-finite split");
    if (depth[i] >= kd_stack_size - 1) fail("deeper than " + std::to_string(kd_stack_size - 1));
    const std::uint8_t d = static_cast<std::uint8_t>(depth[i] + 1);
    if (depth[i + 1] != 0 || depth[above] != 0) fail("node " + std::to_string(i) + " shares a child");
    depth[i + 1] = d;
    depth[above] = d;
  }
  for (std::uint32_t p : prims)
    if (p >= this->mesh().triangle_count() || !this->mesh().is_finite_triangle(p))
      fail("reference to triangle " + std::to_string(p) + ", which is out of range or not finite");
}

std::shared_ptr<const KdTreeScene> KdTreeScene::build(Mesh mesh, const BuildOptions& options) {
  options.validate();
  const auto start = std::chrono::steady_clock::now();
  auto storage = std::make_shared<KdBuildResult>(build_kdtree(mesh, options));
  KdTreeArrays arrays;
  arrays.nodes = storage->nodes;
  arrays.prim_indices = storage->prim_indices;
  arrays.bounds = storage->bounds;
  arrays.options = options;
  arrays.owner = storage;
  arrays.build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return std::make_shared<const KdTreeScene>(std::move(mesh), std::move(arrays));
}

SceneStats KdTreeScene::stats() const {
  SceneStats s;
  s.structure = Structure::kdtree;
  s.width = 1;
  s.triangles = mesh().triangle_count();
  s.referenced_triangles = arrays_.prim_indices.size();
  s.bytes = arrays_.nodes.size_bytes() + arrays_.prim_indices.size_bytes();
  s.bytes_per_triangle = s.triangles > 0 ? static_cast<double>(s.bytes) / static_cast<double>(s.triangles) : 0.0;
  s.build_seconds = arrays_.build_seconds;
  if (arrays_.nodes.empty()) return s;

  // Walk the tree with each node's box (split from the root box) to count nodes and sum the SAH cost:
  // sum over inner nodes of K_T * P(node) plus sum over leaves of K_I * count * P(leaf), P = measure / root measure.
  const KdCosts costs = KdCosts::from(arrays_.options);
  const bool use_length = kd_box_measure(arrays_.bounds, false) <= 0.0;
  const double root_measure = kd_box_measure(arrays_.bounds, use_length);
  struct Item {
    std::uint32_t node;
    Aabb box;
    int depth;
  };
  std::vector<Item> stack{{0, arrays_.bounds, 1}};
  double sah = 0.0;
  while (!stack.empty()) {
    const Item it = stack.back();
    stack.pop_back();
    const KdNode& n = arrays_.nodes[it.node];
    const double p = root_measure > 0.0 ? kd_box_measure(it.box, use_length) / root_measure : 1.0;
    s.depth = std::max(s.depth, it.depth);
    if (n.is_leaf()) {
      ++s.leaves;
      if (s.leaf_size_histogram.size() <= n.count()) s.leaf_size_histogram.resize(n.count() + 1, 0);
      ++s.leaf_size_histogram[n.count()];
      sah += costs.intersection * p * n.count();
      continue;
    }
    ++s.nodes;
    sah += costs.traversal * p;
    Aabb below = it.box, above = it.box;
    const float split = n.split();
    if (n.axis() == 0) below.hi.x = above.lo.x = split;
    if (n.axis() == 1) below.hi.y = above.lo.y = split;
    if (n.axis() == 2) below.hi.z = above.lo.z = split;
    stack.push_back({n.above_child(), above, it.depth + 1});
    stack.push_back({it.node + 1, below, it.depth + 1});
  }
  s.sah_cost = sah;
  return s;
}

std::shared_ptr<const SceneImpl> make_kdtree_scene(Mesh mesh, const BuildOptions& options) {
  return KdTreeScene::build(std::move(mesh), options);
}

}  // namespace mq::detail
