#include "build/wide_builder.hpp"

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <memory>
#include <string>

#include "build/executor.hpp"
#include "build/local_tree.hpp"
#include "build/morton_order.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {
namespace {

constexpr std::size_t parallel_task_threshold = 1u << 9;  // children with more references become parallel tasks

template <int W>
WideNode<W> empty_node() {
  WideNode<W> n;
  std::memset(&n, 0, sizeof n);  // the tail padding too: trees are compared (and saved) bytewise
  for (int i = 0; i < W; ++i) {
    n.lo_x[i] = n.lo_y[i] = n.lo_z[i] = inf;
    n.hi_x[i] = n.hi_y[i] = n.hi_z[i] = -inf;
    n.child[i] = ChildRef::empty;  // leaf lanes keep this until the blocks are numbered
  }
  return n;
}

/// Room for the nodes and leaves of a tree over n references (a guess; the vectors still grow if needed).
template <int W>
void reserve_for(LocalTree<W>& t, std::size_t n) {
  t.nodes.reserve(n / (W == 4 ? 8 : 16) + 4);
  t.leaves.reserve(n / 4 + 4);
}

/// Room for what a parallel task's own LocalTree holds: its root node and the subtrees of its children below
/// parallel_task_threshold, never those of its big children (each builds into a LocalTree of its own). Sized for
/// W such children: reserving for the task's whole range instead gave every task over ~128K references a
/// huge-page-backed reservation of which it touched one 2 MiB page (zeroed by the kernel) for a few nodes.
template <int W>
void reserve_for_task(LocalTree<W>& t, std::size_t n) {
  reserve_for(t, std::min<std::size_t>(n, W * parallel_task_threshold));
}

/// A BuildRange that is written before it is read, left uninitialised until then: a wide node's collapse holds 3 W
/// of them (~200 bytes each), and default-initialising them was most of build_node's own time.
union RangeSlot {
  BuildRange r;
  RangeSlot() {}
};

template <int W>
class WideBuilder {
 public:
  /// `parallel`: build big children as separate tasks (linked subtrees); else inline. Same tree either way.
  /// `fill`: fill free lanes by splitting multi-block leaves (binned-SAH builds; fast builds keep their leaves).
  WideBuilder(const BinnedSah& sah, bool parallel, bool fill) : sah_(sah), parallel_(parallel), fill_(fill) {}

  /// Builds the wide node for the planned inner range `r` (and its subtree) into `out`; returns its index.
  std::uint32_t build_node(const BuildRange& r, LocalTree<W>& out) const {
    // Collapse: open the inner child with the largest surface area (first on ties) until W children.
    RangeSlot kids[W];
    Opened opened[W];  // opened[i]: kids[i]'s split, when already made (done)
    int count = 1;
    kids[0].r = r;
    while (count < W) {
      int open = -1;
      double open_area = -1.0;
      for (int i = 0; i < count; ++i) {
        if (kids[i].r.split.kind == Split::leaf) continue;
        const double area = kids[i].r.box.half_area();
        if (area > open_area) {
          open = i;
          open_area = area;
        }
      }
      if (open < 0 && fill_) {
        // No inner kid left but lanes free: split the largest leaf that needs more than one block (Embree's wide
        // builder likewise splits children until the node is full). The binary SAH preferred one leaf to a node
        // visit plus two leaves, but inside a wide node the split costs no visit, only a lane: the leaf's rays
        // then test the blocks of the halves they enter instead of every block. The halves are planned like any
        // range, so a half that the SAH splits again and finds no free lane becomes a node of its own: a few more
        // nodes (bvh8 armadillo 1471 -> 1477) for a lower SAH cost (bvh8: sphere20k 12.7 -> 11.2, armadillo
        // 9.43 -> 8.90, overlap 14.8 -> 13.7). Single-ray kernel, one thread, in-process interleaved, min of 15
        // (camera / random / random any hit / shadow): sphere20k -3 / -5 / -9 / -13%, armadillo -2 / -2 / -0.5 /
        // -2%, overlap +2.4 / +1.7 / +1.1 / +0.5%.
        for (int i = 0; i < count; ++i) {
          if (!sah_.multi_block(kids[i].r)) continue;
          const double area = kids[i].r.box.half_area();
          if (area > open_area) {
            open = i;
            open_area = area;
          }
        }
        if (open >= 0) sah_.plan_split(kids[open].r);
      }
      if (open < 0) break;
      if (!opened[open].done) split_frontier(kids, opened, count, open);
      for (int i = count; i > open + 1; --i) kids[i].r = kids[i - 1].r, opened[i] = opened[i - 1];
      kids[open].r = opened[open].left.r;
      kids[open + 1].r = opened[open].right.r;
      opened[open].done = opened[open + 1].done = false;
      ++count;
    }

    const auto index = static_cast<std::uint32_t>(out.nodes.size());
    out.nodes.push_back(empty_node<W>());
    for (int i = 0; i < count; ++i) {
      WideNode<W>& n = out.nodes[index];
      const BuildBox& b = kids[i].r.box;  // exact float min/max of the triangles' corners: conservative
      n.lo_x[i] = b.lo[0], n.lo_y[i] = b.lo[1], n.lo_z[i] = b.lo[2];
      n.hi_x[i] = b.hi[0], n.hi_y[i] = b.hi[1], n.hi_z[i] = b.hi[2];
    }

    // Leaves and small subtrees in lane order, here; big subtrees as parallel tasks, linked in lane order.
    int big[W];
    int big_count = 0;
    for (int i = 0; i < count; ++i) {
      const BuildRange& k = kids[i].r;
      if (k.split.kind == Split::leaf) {
        out.leaves.push_back({static_cast<std::uint32_t>(k.begin), static_cast<std::uint32_t>(k.size()), index,
                              static_cast<std::uint32_t>(i)});
      } else if (k.size() >= parallel_task_threshold) {
        big[big_count++] = i;
      } else {
        const std::uint32_t child = build_node(k, out);
        out.nodes[index].child[i] = ChildRef::make_inner(child);
      }
    }
    if (big_count > 0 && !parallel_) {  // the same nodes, in the same order, as linking subtrees built apart
      for (int j = 0; j < big_count; ++j) {
        const std::uint32_t child = build_node(kids[big[j]].r, out);
        out.nodes[index].child[big[j]] = ChildRef::make_inner(child);
      }
    } else if (big_count > 0) {
      std::unique_ptr<LocalTree<W>> sub[W];
      for (int j = 0; j < big_count; ++j) {
        sub[j] = std::make_unique<LocalTree<W>>();
        reserve_for_task(*sub[j], kids[big[j]].r.size());
      }
      parallel_for(std::size_t(big_count), 1, [&](std::size_t b, std::size_t e) {
        for (std::size_t j = b; j < e; ++j) {
          build_node(kids[big[j]].r, *sub[j]);
          sub[j]->finish();
        }
      });
      for (int j = 0; j < big_count; ++j)
        out.subs.push_back({std::move(sub[j]), index, static_cast<std::uint32_t>(big[j]), out.nodes.size(),
                            out.leaves.size()});
    }
    return index;
  }

 private:
  /// A kid's split, made ahead of the collapse's choice (see split_frontier).
  struct Opened {
    bool done = false;
    RangeSlot left, right;  ///< valid when done
  };

  /// Splits kids[open], which the collapse opens next. In a parallel build, when the other unsplit inner kids are
  /// big and the node still has room for all of them, they are split too, side by side: on a balanced tree the
  /// collapse opens every one of them next (the root's 8-wide node is three binary levels), and splitting them one
  /// after another left the second thread idle at the top of the tree, where every range is one task. The tree
  /// does not change: a split depends only on the range's references as a set (binning merges exactly, the
  /// partition is a function of each reference's side), and a kid split ahead but then left unopened is split
  /// again by its own build_node, where partitioning the already partitioned range moves nothing and plans the
  /// same children. Median splits are not made ahead: nth_element is not idempotent (a second call may permute
  /// each side), so a kid split twice could end in a different order.
  void split_frontier(RangeSlot* kids, Opened* opened, int count, int open) const {
    int todo[W];
    int n = 0;
    todo[n++] = open;
    if (parallel_ && kids[open].r.size() >= parallel_task_threshold) {
      for (int i = 0; i < count; ++i)
        if (i != open && !opened[i].done && kids[i].r.split.kind == Split::sah &&
            kids[i].r.size() >= parallel_task_threshold)
          todo[n++] = i;
      if (n > W - count) n = 1;  // room to open only some of them: which ones depends on their children's areas
    }
    if (n == 1) {
      sah_.split(kids[open].r, opened[open].left.r, opened[open].right.r);
    } else {
      parallel_for(std::size_t(n), 1, [&](std::size_t b, std::size_t e) {
        for (std::size_t j = b; j < e; ++j)
          sah_.split(kids[todo[j]].r, opened[todo[j]].left.r, opened[todo[j]].right.r);
      });
    }
    for (int j = 0; j < n; ++j) opened[todo[j]].done = true;
  }

  const BinnedSah& sah_;
  bool parallel_;
  bool fill_;
};

/// Writes block b from its lanes' triangle ids (`prims`: W ids, invalid_prim in padding lanes, lane 0 valid).
template <int W>
void fill_block(TriangleBlock<W>& b, const Mesh& mesh, const std::uint32_t* prims) {
  if constexpr (W == 8) {
    // The eight triangles' first eight corner coordinates (v0 xyz, v1 xyz, v2 xy) as records, transposed at once
    // into the block's first eight arrays (v0_x .. v2_y, consecutive); v2_z lane by lane. The same values as a
    // lane-by-lane copy, with 8 vector stores instead of 64 scalar ones.
    static_assert(offsetof(TriangleBlock<8>, v2_y) == 7 * 8 * sizeof(float));
    alignas(32) float rec[8][8];
    for (std::uint32_t l = 0; l < 8; ++l) {
      const Triangle t = mesh.triangle(prims[l] != invalid_prim ? prims[l] : prims[0]);
      float* r = rec[l];
      r[0] = t.v0.x, r[1] = t.v0.y, r[2] = t.v0.z, r[3] = t.v1.x, r[4] = t.v1.y, r[5] = t.v1.z;
      r[6] = t.v2.x, r[7] = t.v2.y;
      b.v2_z[l] = t.v2.z;
      b.prim[l] = prims[l];
    }
    simd::transpose_8x8(rec[0], b.v0_x, 8);
  } else {
    for (std::uint32_t l = 0; l < W; ++l) {
      // Padding lanes repeat lane 0's (finite) vertices with an invalid id.
      const Triangle t = mesh.triangle(prims[l] != invalid_prim ? prims[l] : prims[0]);
      b.v0_x[l] = t.v0.x, b.v0_y[l] = t.v0.y, b.v0_z[l] = t.v0.z;
      b.v1_x[l] = t.v1.x, b.v1_y[l] = t.v1.y, b.v1_z[l] = t.v1.z;
      b.v2_x[l] = t.v2.x, b.v2_y[l] = t.v2.y, b.v2_z[l] = t.v2.z;
      b.prim[l] = prims[l];
    }
  }
}

}  // namespace

template <int W>
WideBvh<W> build_wide_bvh(PrimRefs input, const Mesh& mesh, const SahParams& params, bool fast) {
  WideBvh<W> out;
  LargeVector<PrimRef>& refs = input.refs;
  if (refs.empty()) return out;
  std::vector<std::uint32_t> morton_codes;
  SahParams plan_params = params;
  if (fast) {
    morton_codes = sort_by_morton(refs, input.centroid_bounds);
    plan_params.morton_codes = morton_codes.data();
  }
  const BinnedSah sah(refs.data(), plan_params);
  BuildRange root;
  root.begin = 0;
  root.end = refs.size();
  root.box = input.bounds;
  root.cbox = input.centroid_bounds;
  sah.plan(root);
  const bool fill = !fast;
  if (fill && root.split.kind == Split::leaf && sah.multi_block(root)) sah.plan_split(root);  // as any node's lanes

  LocalTree<W> tree;
  reserve_for(tree, refs.size());
  if (root.split.kind == Split::leaf) {
    // The whole tree is one leaf: lane 0 of a root node.
    tree.nodes.push_back(empty_node<W>());
    WideNode<W>& n = tree.nodes[0];
    n.lo_x[0] = root.box.lo[0], n.lo_y[0] = root.box.lo[1], n.lo_z[0] = root.box.lo[2];
    n.hi_x[0] = root.box.hi[0], n.hi_y[0] = root.box.hi[1], n.hi_z[0] = root.box.hi[2];
    tree.leaves.push_back({0, static_cast<std::uint32_t>(refs.size()), 0, 0});
  } else {
    WideBuilder<W>(sah, resolve_threads(0) > 1, fill).build_node(root, tree);
  }
  tree.finish();
  if (!tree.subs.empty()) {  // lay the linked subtrees out in their final places: one copy of every node
    LargeVector<WideNode<W>> nodes(tree.total_nodes);
    LargeVector<LeafRecord> leaves(tree.total_leaves);
    flatten(tree, nodes.data(), 0, leaves.data(), 0);
    tree.nodes = std::move(nodes);
    tree.leaves = std::move(leaves);
    tree.subs.clear();
  }

  // Number the blocks in leaf order and write the leaf references.
  std::uint32_t block_count = 0;
  for (LeafRecord& leaf : tree.leaves) {
    const std::uint32_t blocks = (leaf.count + W - 1) / W;
    if (blocks > ChildRef::max_leaf_blocks)  // max_leaf_size <= 64 and W >= 4 keep this unreachable
      throw Error("bvh: a leaf of " + std::to_string(leaf.count) + " triangles needs more than " +
                  std::to_string(ChildRef::max_leaf_blocks) + " blocks");
    if (block_count > ChildRef::max_first_block)
      throw Error("bvh: more than " + std::to_string(ChildRef::max_first_block) + " triangle blocks");
    tree.nodes[leaf.node].child[leaf.lane] = ChildRef::make_leaf(block_count, blocks);
    leaf.node = block_count;  // from here on: the leaf's first block
    block_count += blocks;
  }
  // The blocks' triangle ids, lane by lane (invalid_prim in padding lanes): then the references and the leaf
  // records are freed before the blocks are allocated, so the blocks can take their just-released pages (no new
  // memory for the kernel to find and clear) and the build's peak holds the references or the blocks, not both.
  LargeVector<std::uint32_t> lane_prims(std::size_t(block_count) * W);
  parallel_for(tree.leaves.size(), 1024, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const LeafRecord& leaf = tree.leaves[i];
      std::uint32_t* dst = lane_prims.data() + std::size_t(leaf.node) * W;
      const std::uint32_t lanes = (leaf.count + W - 1) / W * W;
      for (std::uint32_t k = 0; k < leaf.count; ++k) dst[k] = refs[leaf.first_ref + k].id();
      for (std::uint32_t k = leaf.count; k < lanes; ++k) dst[k] = invalid_prim;
    }
  });
  LargeVector<PrimRef>().swap(refs);
  LargeVector<LeafRecord>().swap(tree.leaves);  // numbered and gathered: the blocks may take its pages too
  out.blocks.resize(block_count);
  // The fill gathers each leaf triangle's three indices and nine coordinates in block order, which is scattered
  // over the mesh: software-pipelined prefetches (the indices two blocks ahead, the vertices one block ahead, once
  // its indices are in cache) overlap those misses instead of waiting on each index -> vertex chain in turn.
  const std::uint32_t* mesh_indices = mesh.indices().data();
  const Vec3* mesh_positions = mesh.positions().data();
  const std::uint32_t* prims = lane_prims.data();
  auto prefetch_indices = [&](std::size_t block) {
    for (std::size_t l = block * W; l < (block + 1) * W && prims[l] != invalid_prim; ++l)
      __builtin_prefetch(mesh_indices + 3 * std::size_t(prims[l]));
  };
  auto prefetch_vertices = [&](std::size_t block) {
    for (std::size_t l = block * W; l < (block + 1) * W && prims[l] != invalid_prim; ++l) {
      const std::uint32_t* tri = mesh_indices + 3 * std::size_t(prims[l]);
      __builtin_prefetch(mesh_positions + tri[0]);
      __builtin_prefetch(mesh_positions + tri[1]);
      __builtin_prefetch(mesh_positions + tri[2]);
    }
  };
  parallel_for(block_count, 1024, [&](std::size_t begin, std::size_t end) {
    if (begin < end) prefetch_indices(begin);
    if (begin + 1 < end) prefetch_indices(begin + 1);
    if (begin < end) prefetch_vertices(begin);
    for (std::size_t b = begin; b < end; ++b) {
      if (b + 2 < end) prefetch_indices(b + 2);
      if (b + 1 < end) prefetch_vertices(b + 1);
      fill_block(out.blocks[b], mesh, prims + b * W);
    }
  });
  out.nodes = std::move(tree.nodes);
  return out;
}

template WideBvh<4> build_wide_bvh<4>(PrimRefs, const Mesh&, const SahParams&, bool);
template WideBvh<8> build_wide_bvh<8>(PrimRefs, const Mesh&, const SahParams&, bool);

}  // namespace mq::detail
