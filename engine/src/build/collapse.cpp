#include "build/collapse.hpp"

#include <cstring>
#include <string>

#include "build/executor.hpp"

namespace mq::detail {
namespace {

struct LeafRecord {
  std::uint32_t first_ref, count, first_block;
};

template <int W>
WideNode<W> empty_node() {
  WideNode<W> n;
  std::memset(&n, 0, sizeof n);  // the tail padding too: trees are compared (and saved) bytewise
  for (int i = 0; i < W; ++i) {
    n.lo_x[i] = n.lo_y[i] = n.lo_z[i] = inf;
    n.hi_x[i] = n.hi_y[i] = n.hi_z[i] = -inf;
    n.child[i] = ChildRef::empty;
  }
  return n;
}

template <int W>
class Collapser {
 public:
  Collapser(const BinaryTree& tree, WideBvh<W>& out) : bin_(tree.nodes.data()), out_(out) {
    // Typical sizes (leaves of ~half the maximum): growth beyond them is amortised.
    leaves_.reserve(tree.refs.size() / 2 + 1);
    out_.nodes.reserve(tree.refs.size() / (2 * (W - 1)) + 1);
  }

  void run() {
    if (bin_[0].is_leaf()) {
      // The whole tree is one leaf: lane 0 of a root node.
      out_.nodes.push_back(empty_node<W>());
      set_child(0, 0, 0);
    } else {
      make_node(0);
    }
  }

  const LargeVector<LeafRecord>& leaves() const { return leaves_; }
  std::uint32_t block_count() const { return block_count_; }

 private:
  /// Creates the wide node for inner binary node `slot`; returns its index.
  std::uint32_t make_node(std::uint32_t slot) {
    const auto index = static_cast<std::uint32_t>(out_.nodes.size());
    out_.nodes.push_back(empty_node<W>());
    std::uint32_t kids[W] = {slot + 1, bin_[slot].index};
    int count = 2;
    while (count < W) {
      // Open the inner child with the largest surface area (first one on ties); its children take its place.
      int open = -1;
      double open_area = -1.0;
      for (int i = 0; i < count; ++i) {
        const BinaryNode& c = bin_[kids[i]];
        if (!c.is_leaf() && c.half_area() > open_area) {
          open = i;
          open_area = c.half_area();
        }
      }
      if (open < 0) break;
      const std::uint32_t opened = kids[open];
      for (int i = count; i > open + 1; --i) kids[i] = kids[i - 1];
      kids[open] = opened + 1;
      kids[open + 1] = bin_[opened].index;
      ++count;
    }
    for (int i = 0; i < count; ++i) set_child(index, i, kids[i]);
    return index;
  }

  void set_child(std::uint32_t node, int lane, std::uint32_t slot) {
    const BinaryNode& c = bin_[slot];
    std::uint32_t ref;
    if (c.is_leaf()) {
      const std::uint32_t blocks = (c.count + W - 1) / W;
      if (blocks > ChildRef::max_leaf_blocks)
        throw Error("bvh: a leaf of " + std::to_string(c.count) + " triangles needs more than " +
                    std::to_string(ChildRef::max_leaf_blocks) + " blocks");
      if (block_count_ > ChildRef::max_first_block)
        throw Error("bvh: more than " + std::to_string(ChildRef::max_first_block) + " triangle blocks");
      ref = ChildRef::make_leaf(block_count_, blocks);
      leaves_.push_back({c.index, c.count, block_count_});
      block_count_ += blocks;
    } else {
      ref = ChildRef::make_inner(make_node(slot));  // may reallocate out_.nodes: index it afterwards
    }
    WideNode<W>& n = out_.nodes[node];
    n.lo_x[lane] = c.lo[0];
    n.lo_y[lane] = c.lo[1];
    n.lo_z[lane] = c.lo[2];
    n.hi_x[lane] = c.hi[0];
    n.hi_y[lane] = c.hi[1];
    n.hi_z[lane] = c.hi[2];
    n.child[lane] = ref;
  }

  const BinaryNode* bin_;
  WideBvh<W>& out_;
  LargeVector<LeafRecord> leaves_;
  std::uint32_t block_count_ = 0;
};

template <int W>
void fill_block(TriangleBlock<W>& b, const Mesh& mesh, const PrimRef* refs, std::uint32_t count) {
  for (std::uint32_t l = 0; l < W; ++l) {
    // Padding lanes repeat lane 0's (finite) vertices with an invalid id.
    const std::uint32_t prim = l < count ? refs[l].id() : invalid_prim;
    const Triangle t = mesh.triangle(refs[l < count ? l : 0].id());
    b.v0_x[l] = t.v0.x, b.v0_y[l] = t.v0.y, b.v0_z[l] = t.v0.z;
    b.v1_x[l] = t.v1.x, b.v1_y[l] = t.v1.y, b.v1_z[l] = t.v1.z;
    b.v2_x[l] = t.v2.x, b.v2_y[l] = t.v2.y, b.v2_z[l] = t.v2.z;
    b.prim[l] = prim;
  }
}

}  // namespace

template <int W>
WideBvh<W> collapse_to_wide(const BinaryTree& tree, const Mesh& mesh) {
  WideBvh<W> out;
  if (tree.refs.empty()) return out;
  Collapser<W> collapser(tree, out);
  collapser.run();
  out.blocks.resize(collapser.block_count());
  const auto& leaves = collapser.leaves();
  parallel_for(leaves.size(), 1024, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const LeafRecord& leaf = leaves[i];
      for (std::uint32_t k = 0; k * W < leaf.count; ++k)
        fill_block(out.blocks[leaf.first_block + k], mesh, tree.refs.data() + leaf.first_ref + k * W,
                   std::min<std::uint32_t>(W, leaf.count - k * W));
    }
  });
  return out;
}

template WideBvh<4> collapse_to_wide<4>(const BinaryTree&, const Mesh&);
template WideBvh<8> collapse_to_wide<8>(const BinaryTree&, const Mesh&);

}  // namespace mq::detail
