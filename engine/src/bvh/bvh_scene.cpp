// BvhScene<W>::build (prim refs -> binned SAH, collapsed to W-wide nodes -> triangle blocks), the factory, stats().
#include "bvh/bvh_scene.hpp"

#include <algorithm>
#include <chrono>

#include "build/executor.hpp"
#include "build/prim_refs.hpp"
#include "build/wide_builder.hpp"

namespace mq::detail {
namespace {

/// Owns the arrays a built BvhArrays views.
template <int W>
struct BvhStorage {
  WideBvh<W> bvh;
};

Aabb child_box(const auto& node, int lane) {
  return {{node.lo_x[lane], node.lo_y[lane], node.lo_z[lane]}, {node.hi_x[lane], node.hi_y[lane], node.hi_z[lane]}};
}

double half_area(const Aabb& b) {
  if (b.is_empty()) return 0.0;
  const double ex = double(b.hi.x) - b.lo.x, ey = double(b.hi.y) - b.lo.y, ez = double(b.hi.z) - b.lo.z;
  return ex * ey + ey * ez + ez * ex;
}

/// Walks the wide tree once, accumulating stats (recursion depth is bounded by the builder's depth bound).
template <int W>
struct StatsWalker {
  const BvhArrays<W>& a;
  SceneStats& s;
  double sah = 0.0;

  void node(std::uint32_t index, int depth) {
    const WideNode<W>& n = a.nodes[index];
    s.depth = std::max(s.depth, depth);
    for (int i = 0; i < W; ++i) {
      const std::uint32_t ref = n.child[i];
      if (ChildRef::is_empty(ref)) continue;
      const double area = half_area(child_box(n, i));
      if (ChildRef::is_inner(ref)) {
        sah += a.options.traversal_cost * area;
        node(ChildRef::node_index(ref), depth + 1);
        continue;
      }
      std::uint64_t tris = 0;
      const std::uint32_t first = ChildRef::first_block(ref), count = ChildRef::block_count(ref);
      for (std::uint32_t b = first; b < first + count; ++b)
        for (int l = 0; l < W; ++l) tris += a.blocks[b].prim[l] != invalid_prim ? 1 : 0;
      ++s.leaves;
      s.referenced_triangles += tris;
      if (s.leaf_size_histogram.size() <= tris) s.leaf_size_histogram.resize(tris + 1, 0);
      ++s.leaf_size_histogram[tris];
      sah += a.options.intersection_cost * count * area;
    }
  }
};

}  // namespace

template <int W>
std::shared_ptr<const BvhScene<W>> BvhScene<W>::build(Mesh mesh, const BuildOptions& options) {
  options.validate();
  const auto start = std::chrono::steady_clock::now();
  auto storage = std::make_shared<BvhStorage<W>>();
  with_threads(options.threads, [&] {
    SahParams params;
    params.bins = options.bins;
    params.max_leaf_size = options.max_leaf_size;
    // The SAH leaf cost counts 8-triangle units for both widths. For BVH4, counting its own 4-wide blocks split
    // ranges of 5..16 triangles that run faster as one leaf: on armadillo_s2 (832K triangles, t1, CPU time, min
    // of 4) units of 8 build 30% faster and trace random rays 17% faster, camera rays the same. For BVH8, units of
    // 16 would build 22% faster but trace shadow rays up to 7% slower, so it stays at 8.
    params.block_width = 8;
    params.traversal_cost = options.traversal_cost;
    params.intersection_cost = options.intersection_cost;
    storage->bvh = build_wide_bvh<W>(compute_prim_refs(mesh), mesh, params, options.quality == BuildQuality::fast);
  });
  BvhArrays<W> arrays;
  arrays.nodes = storage->bvh.nodes;
  arrays.blocks = storage->bvh.blocks;
  arrays.owner = storage;
  arrays.options = options;
  arrays.options.width = W;
  arrays.build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return std::make_shared<const BvhScene<W>>(std::move(mesh), std::move(arrays));
}

template <int W>
SceneStats BvhScene<W>::stats() const {
  SceneStats s;
  s.structure = Structure::bvh;
  s.width = W;
  s.triangles = mesh().triangle_count();
  s.nodes = arrays_.nodes.size();
  s.bytes = arrays_.nodes.size() * sizeof(WideNode<W>) + arrays_.blocks.size() * sizeof(TriangleBlock<W>);
  s.bytes_per_triangle = s.triangles ? double(s.bytes) / double(s.triangles) : 0.0;
  s.build_seconds = arrays_.build_seconds;
  if (arrays_.nodes.empty()) return s;
  // SAH cost: sum over nodes and leaves of (half area / root half area) x cost, the root visit included.
  const WideNode<W>& root = arrays_.nodes[0];
  Aabb root_box;
  for (int i = 0; i < W; ++i)
    if (!ChildRef::is_empty(root.child[i])) root_box.grow(child_box(root, i));
  StatsWalker<W> walker{arrays_, s};
  walker.node(0, 1);
  const double root_area = half_area(root_box);
  s.sah_cost = root_area > 0.0 ? arrays_.options.traversal_cost + walker.sah / root_area : 0.0;
  return s;
}

template class BvhScene<4>;
template class BvhScene<8>;

std::shared_ptr<const SceneImpl> make_bvh_scene(Mesh mesh, const BuildOptions& options) {
  if (options.width == 4) return BvhScene<4>::build(std::move(mesh), options);
  return BvhScene<8>::build(std::move(mesh), options);
}

}  // namespace mq::detail
