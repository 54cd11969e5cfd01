// validate_bvh_tree: the shared tree walk with no triangle bounds (structure only). validate_bvh_blocks: one
// branch-free SIMD pass over the blocks (prim ids and corner bits), accumulating failures over the whole range;
// only a failing range is re-read lane by lane, which names the first bad lane.
#include "io/bvh_integrity.hpp"

#include <cstdint>

#include "io/bvh_tree_walk.hpp"
#include "meshquery/types.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {
namespace {

using namespace bvh_walk;

// The tree walk's bounds source at the integrity level: every block empty, so no containment is checked.
struct NoBoxes {
  BlockBox operator()(std::size_t) const { return {{inf, inf, inf}, {-inf, -inf, -inf}}; }
};

// The lane-by-lane check of a range the fast pass rejected; throws for its first bad lane.
template <int W>
void fail_first_lane(std::span<const TriangleBlock<W>> blocks, std::size_t begin, std::size_t end,
                     std::size_t triangle_count, const Walk& walk) {
  for (std::size_t b = begin; b < end; ++b) {
    const TriangleBlock<W>& blk = blocks[b];
    for (int k = 0; k < W; ++k) {
      const std::uint32_t p = blk.prim[k];
      if (p == invalid_prim) continue;
      const std::string lane = "block " + std::to_string(b) + " lane " + std::to_string(k);
      if (p >= triangle_count)
        walk.fail(lane + ": prim id " + std::to_string(p) + " >= triangle count " + std::to_string(triangle_count));
      const Vec3 corners[3] = {{blk.v0_x[k], blk.v0_y[k], blk.v0_z[k]},
                               {blk.v1_x[k], blk.v1_y[k], blk.v1_z[k]},
                               {blk.v2_x[k], blk.v2_y[k], blk.v2_z[k]}};
      if (!is_usable(corners[0]) || !is_usable(corners[1]) || !is_usable(corners[2]))
        walk.fail(lane + ": prim " + std::to_string(p) + " has non-finite corners but is stored");
    }
  }
  walk.fail("blocks [" + std::to_string(begin) + ", " + std::to_string(end) + ") rejected");  // unreachable
}

}  // namespace

template <int W>
void validate_bvh_tree(std::span<const WideNode<W>> nodes, std::size_t block_count, const std::string& name) {
  const Walk walk{name};
  if (nodes.empty()) {
    if (block_count != 0) walk.fail("no nodes but " + std::to_string(block_count) + " blocks");
    return;
  }
  if (nodes.size() > 0x7FFFFFFFull) walk.fail("more nodes than 31-bit child references can address");
  TreeWalk<W, NoBoxes>(nodes, block_count, NoBoxes{}, walk).run();
}

template <int W>
BvhTreeCheck<W>::BvhTreeCheck(std::span<const WideNode<W>> nodes, std::size_t block_count, const std::string& name)
    : nodes_(nodes), block_count_(block_count), name_(name), depth_(nodes.size(), 0),
      block_used_((block_count + 63) / 64, 0) {
  if (!nodes.empty()) depth_[0] = 1;
}

template <int W>
void BvhTreeCheck<W>::check(std::size_t begin, std::size_t end) {
  const Walk walk{name_};
  if (nodes_.empty() || general_) return;  // (finish decides)
  if (nodes_.size() > 0x7FFFFFFFull) walk.fail("more nodes than 31-bit child references can address");
  for (std::size_t i = begin; i < end; ++i) {
    if (depth_[i] == 0) {  // no parent before it: not pre-order (or unreachable), for the general walk
      general_ = true;
      return;
    }
    const WideNode<W>& node = nodes_[i];
    check_lane_boxes<W>(node, i, walk);
    for (int j = 0; j < W; ++j) {
      const std::uint32_t ref = node.child[j];
      if (ChildRef::is_empty(ref)) continue;
      if (ChildRef::is_leaf(ref)) {
        const std::uint32_t first = ChildRef::first_block(ref), count = ChildRef::block_count(ref);
        if (std::uint64_t{first} + count > block_count_)
          walk.fail(at(i, j) + ": leaf blocks [" + std::to_string(first) + ", " +
                    std::to_string(std::uint64_t{first} + count) + ") exceed the " + std::to_string(block_count_) +
                    " blocks");
        for (std::uint32_t b = first; b < first + count; ++b) {
          std::uint64_t& w = block_used_[b / 64];
          const std::uint64_t m = std::uint64_t{1} << (b % 64);
          if ((w & m) != 0) walk.fail(at(i, j) + ": block " + std::to_string(b) + " belongs to two leaves");
          w |= m;
        }
        used_blocks_ += count;
        continue;
      }
      const std::uint32_t c = ChildRef::node_index(ref);
      if (c >= nodes_.size())
        walk.fail(at(i, j) + ": child node " + std::to_string(c) + " >= node count " + std::to_string(nodes_.size()));
      if (c <= i) {  // a child before its parent (or a cycle): for the general walk
        general_ = true;
        return;
      }
      if (depth_[c] != 0)
        walk.fail(at(i, j) + ": node " + std::to_string(c) + " is referenced twice (cycle or sharing)");
      if (depth_[i] + 1 > max_loaded_tree_depth)
        walk.fail(at(i, j) + ": tree deeper than " + std::to_string(max_loaded_tree_depth) + " levels");
      depth_[c] = static_cast<std::uint8_t>(depth_[i] + 1);
    }
  }
}

template <int W>
void BvhTreeCheck<W>::finish() {
  if (nodes_.empty() || general_) return validate_bvh_tree<W>(nodes_, block_count_, name_);
  if (used_blocks_ != block_count_)
    for (std::size_t b = 0; b < block_count_; ++b)
      if (((block_used_[b / 64] >> (b % 64)) & 1u) == 0)
        Walk{name_}.fail("block " + std::to_string(b) + " belongs to no leaf");
}

template <int W>
void validate_bvh_blocks(std::span<const TriangleBlock<W>> blocks, std::size_t begin, std::size_t end,
                         std::size_t triangle_count, const std::string& name) {
  using VI = simd::vint<W>;
  // prim >= triangle_count as unsigned numbers: both with the sign bit flipped, compared signed. A lane is padding
  // exactly when its prim is invalid_prim (-1); triangle_count < invalid_prim (the mesh's limit).
  const VI flip(std::int32_t(0x80000000u)), padding(-1);
  const VI limit(static_cast<std::int32_t>(static_cast<std::uint32_t>(triangle_count) ^ 0x80000000u));
  const VI abs_mask(0x7FFFFFFF), max_bits(static_cast<std::int32_t>(bits_of(max_coordinate)));
  VI bad(0);
  for (std::size_t b = begin; b < end; ++b) {
    const TriangleBlock<W>& blk = blocks[b];
    const VI prim = simd::load_int<W>(blk.prim);
    VI lane_bad = simd::select<W>((prim ^ flip) >= limit, VI(-1), VI(0));
    const float* coords = blk.v0_x;  // the nine coordinate arrays, W floats each
    for (int c = 0; c < 9; ++c)
      lane_bad |= simd::select<W>((simd::as_int<W>(simd::load<W>(coords + c * W)) & abs_mask) > max_bits, VI(-1), VI(0));
    bad |= simd::select<W>(prim != padding, lane_bad, VI(0));
  }
  if (xsimd::any(bad != VI(0))) fail_first_lane<W>(blocks, begin, end, triangle_count, Walk{name});
}

template void validate_bvh_tree<4>(std::span<const WideNode<4>>, std::size_t, const std::string&);
template void validate_bvh_tree<8>(std::span<const WideNode<8>>, std::size_t, const std::string&);
template class BvhTreeCheck<4>;
template class BvhTreeCheck<8>;
template void validate_bvh_blocks<4>(std::span<const TriangleBlock<4>>, std::size_t, std::size_t, std::size_t,
                                     const std::string&);
template void validate_bvh_blocks<8>(std::span<const TriangleBlock<8>>, std::size_t, std::size_t, std::size_t,
                                     const std::string&);

}  // namespace mq::detail
