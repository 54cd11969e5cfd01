#include "io/bvh_validation.hpp"
#include "io/bvh_tree_walk.hpp"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

#include "build/executor.hpp"
#include "io/file_bytes.hpp"
#include "meshquery/types.hpp"
#include "simd/vfloat.hpp"

// validate_bvh on one thread: one depth-first walk of the tree that checks each leaf's blocks when it reaches them
// (each stored triangle against the mesh, then the block's bounds against the lane boxes above it), plus a count of
// the mesh's finite triangles; bit sets are the only scratch (fresh scratch pages cost more than the checks they
// serve). On more threads: the blocks in array order in chunks on every thread (atomic bit set), recording each
// block's bounds in a scratch array (on huge pages), then the same walk over the recorded bounds; a block failure
// there is re-run on one thread for its message. Fast paths accumulate failures without branching per lane; a
// failing block is re-checked lane by lane, which names the first bad lane.

namespace mq::detail {
namespace {

using namespace bvh_walk;

// The block check: every lane is padding or a distinct, in-range prim whose stored corners are bitwise the mesh's
// and usable. Each block's index triples and then its corners are gathered in two rounds of independent loads,
// prefetched several blocks ahead, so the cache misses into the mesh overlap instead of forming a chain per lane.
template <int W>
class BlockCheck {
 public:
  /// `boxes` (blocks.size() entries) receives each good block's bounds from run_range; check_one needs none.
  BlockCheck(const Mesh& mesh, std::span<const TriangleBlock<W>> blocks, const Walk& walk, bool concurrent,
             BlockBox* boxes = nullptr)
      : mesh_(mesh), blocks_(blocks), boxes_(boxes), walk_(walk), prim_seen_(mesh.triangle_count(), concurrent),
        gathers_fit_(use_gathers()) {}

  /// Checks block b (in whatever order the tree walk reaches the blocks) and returns its bounds; throws on its
  /// first bad lane. Prefetches the blocks that follow b in the array, as the pass over a range does: the builder
  /// lays the blocks out in (nearly) the walk's order. `before_blocks` as for validate_bvh, called so that every
  /// block read here (b and the prefetch lead) is covered.
  BlockBox check_one(std::size_t b, const std::function<void(std::size_t)>& before_blocks) {
    const std::size_t n = blocks_.size();
    const std::size_t need = std::min(n, b + index_lead + 1);
    if (before_blocks && need > announced_) {
      announced_ = std::min(n, need + 2 * hook_chunk);
      before_blocks(announced_);
    }
    if (b + block_lead < n) prefetch_block(blocks_[b + block_lead]);
    if (b + index_lead < n) prefetch_indices(blocks_[b + index_lead]);
    if (b + corner_lead < n) prefetch_corners(blocks_[b + corner_lead]);
    BlockBox box;
    bool marking = false;
    if (!check_block_fast(blocks_[b], marking, stored_, box)) check_block_slow(b, marking);  // throws
    return box;
  }

  /// Stored (non-padding) lanes of the blocks check_one accepted.
  std::size_t stored() const { return stored_; }

  /// Checks blocks [begin, end) (concurrently with other ranges when constructed `concurrent`) and records their
  /// bounds in boxes[b]; returns the stored lanes, or SIZE_MAX when some lane is bad (no message: the one-thread
  /// validation names it).
  std::size_t run_range(std::size_t begin, std::size_t end) {
    std::size_t stored = 0;
    // Software pipeline: block b + block_lead, the index triples of block b + index_lead and the corners of block
    // b + corner_lead are prefetched while block b is checked, so the cache misses of many blocks overlap (one
    // block alone is a chain of dependent misses: its prim ids, their triples, their corners).
    for (std::size_t b = begin; b < std::min(end, begin + index_lead); ++b) prefetch_indices(blocks_[b]);
    for (std::size_t b = begin; b < std::min(end, begin + corner_lead); ++b) prefetch_corners(blocks_[b]);
    for (std::size_t b = begin; b < end; ++b) {
      if (b + block_lead < end) prefetch_block(blocks_[b + block_lead]);
      if (b + index_lead < end) prefetch_indices(blocks_[b + index_lead]);
      if (b + corner_lead < end) prefetch_corners(blocks_[b + corner_lead]);
      bool marking = false;
      if (!check_block_fast(blocks_[b], marking, stored, boxes_[b])) return SIZE_MAX;
    }
    return stored;
  }

  const BitSet& prims_seen() const { return prim_seen_; }

 private:
  // How many blocks ahead the blocks themselves, their index triples and their corners are prefetched (each
  // stage's addresses come from the stage before, which must have arrived by then: without the block stage, reading
  // a block's prim ids to prefetch its triples was itself a cache miss that stalled the pipeline).
  static constexpr std::size_t block_lead = 32, index_lead = 16, corner_lead = 8;
  // Blocks per call of the caller's before_blocks hook.
  static constexpr std::size_t hook_chunk = 256;

  static void prefetch_block(const TriangleBlock<W>& blk) {
    const auto* bytes = reinterpret_cast<const char*>(&blk);
    for (std::size_t line = 0; line < sizeof(blk); line += 64) __builtin_prefetch(bytes + line);
  }

  // Prefetch hints only: out-of-range prims are skipped here and rejected by the check itself.
  void prefetch_indices(const TriangleBlock<W>& blk) const {
    const std::uint32_t* indices = mesh_.indices().data();
    const std::size_t tris = mesh_.triangle_count();
    for (int k = 0; k < W; ++k) {
      const std::uint32_t p = blk.prim[k];
      if (p >= tris) continue;
      __builtin_prefetch(indices + 3 * std::size_t{p});
      __builtin_prefetch(indices + 3 * std::size_t{p} + 2);  // a triple may straddle two cache lines
    }
  }
  void prefetch_corners(const TriangleBlock<W>& blk) const {
    const std::uint32_t* indices = mesh_.indices().data();
    const Vec3* positions = mesh_.positions().data();
    const std::size_t tris = mesh_.triangle_count();
    for (int k = 0; k < W; ++k) {
      const std::uint32_t p = blk.prim[k];
      if (p >= tris) continue;
      for (int c = 0; c < 3; ++c) {  // indices were validated against the vertex count when the mesh was made
        const float* v = &positions[indices[3 * std::size_t{p} + c]].x;
        __builtin_prefetch(v);
        __builtin_prefetch(v + 2);
      }
    }
  }

  // The same check in plain loops over the lanes (two rounds of independent loads: the index triples, then the
  // corners), for meshes too large for 32-bit gather offsets (and in tests: block_loads_override). True when every
  // lane is padding or an in-range, not yet seen prim whose stored corners are bitwise the mesh's and usable; then
  // marks the prims. `marking` tells the slow path that only the marking (a prim repeated inside the block) failed.
  bool check_block_scalar(const TriangleBlock<W>& blk, bool& marking, std::size_t& stored_lanes, BlockBox& box) {
    const std::size_t tris = mesh_.triangle_count();
    if (tris == 0) {  // no mesh to read: only padding lanes are valid
      for (int k = 0; k < W; ++k)
        if (blk.prim[k] != invalid_prim) return false;
      box = bounds_of(blk);
      marking = true;
      return true;
    }
    // Lane masks (all ones for a stored lane, 0 for padding) and the triangle each lane reads (padding lanes
    // read triangle 0, ignored).
    std::uint32_t used[W], tri[W], out_of_range = 0;
    for (int k = 0; k < W; ++k) {
      const std::uint32_t p = blk.prim[k];
      used[k] = p != invalid_prim ? ~0u : 0u;
      out_of_range |= used[k] & static_cast<std::uint32_t>(p >= tris);
      tri[k] = p < tris ? p : 0;
    }
    if (out_of_range != 0) return false;
    // Round 1: every lane's index triple; round 2: the corners, in the block's SoA order (v0 x y z, v1 ..., v2 ...).
    // Each round is independent loads, so the cache misses of all lanes overlap.
    const std::uint32_t* indices = mesh_.indices().data();
    const Vec3* positions = mesh_.positions().data();
    std::uint32_t vertex[3][W];
    for (int k = 0; k < W; ++k)
      for (int c = 0; c < 3; ++c) vertex[c][k] = indices[3 * std::size_t{tri[k]} + c];
    std::uint32_t mesh_bits[9][W];
    for (int k = 0; k < W; ++k)
      for (int c = 0; c < 3; ++c) {
        const Vec3& v = positions[vertex[c][k]];
        mesh_bits[3 * c][k] = bits_of(v.x), mesh_bits[3 * c + 1][k] = bits_of(v.y), mesh_bits[3 * c + 2][k] = bits_of(v.z);
      }
    // A lane is bad when a stored coordinate differs bitwise from the mesh's or the mesh's is not usable (NaN, inf
    // or beyond max_coordinate: |bits| > max_bits), or its prim was stored by an earlier block.
    const std::uint32_t max_bits = bits_of(max_coordinate);
    std::uint32_t bad = 0;
    const auto compare = [&](const float* stored, const std::uint32_t* mesh) {
      for (int k = 0; k < W; ++k)
        bad |= ((mesh[k] ^ bits_of(stored[k])) | static_cast<std::uint32_t>((mesh[k] & 0x7FFFFFFFu) > max_bits)) & used[k];
    };
    compare(blk.v0_x, mesh_bits[0]), compare(blk.v0_y, mesh_bits[1]), compare(blk.v0_z, mesh_bits[2]);
    compare(blk.v1_x, mesh_bits[3]), compare(blk.v1_y, mesh_bits[4]), compare(blk.v1_z, mesh_bits[5]);
    compare(blk.v2_x, mesh_bits[6]), compare(blk.v2_y, mesh_bits[7]), compare(blk.v2_z, mesh_bits[8]);
    if (bad != 0) return false;
    return mark_prims(blk.prim, marking, stored_lanes) && (box = bounds_of(blk), true);
  }

  // The prims of one block whose lanes passed the other checks (each lane invalid_prim or < triangle count): false
  // when one was stored by an earlier block (then none is marked) or twice in this block (`marking` set: the slow
  // path tells the two apart); otherwise marks them all and counts them. Branch-free over the lanes.
  bool mark_prims(const std::uint32_t* prim, bool& marking, std::size_t& stored_lanes) {
    std::uint32_t seen = 0, used_lanes = 0;
    for (int k = 0; k < W; ++k) {
      const std::uint32_t used = prim[k] != invalid_prim;
      used_lanes += used;
      seen |= used & static_cast<std::uint32_t>(prim_seen_.test(used ? prim[k] : 0));
    }
    if (seen != 0) return false;  // stored by an earlier block
    marking = true;
    std::uint32_t repeated = 0;
    for (int k = 0; k < W; ++k)  // a repeat inside the block (or, concurrently, elsewhere)
      if (prim[k] != invalid_prim) repeated |= static_cast<std::uint32_t>(prim_seen_.test_and_set(prim[k]));
    if (repeated != 0) return false;
    stored_lanes += used_lanes;
    return true;
  }

  // Whether the gather path serves this mesh: gather offsets (3 * triangle + corner, 3 * vertex + axis) fit in 31
  // bits, and no test forced the plain loads (block_loads_override).
  bool use_gathers() const {
    const bool fit =
        mesh_.indices().size() < (std::size_t{1} << 31) && 3 * mesh_.positions().size() < (std::size_t{1} << 31);
    return fit && block_loads_override.load(std::memory_order_relaxed) != 2;
  }

  // One block as SIMD lanes: true when every lane is padding or an in-range, not yet seen prim whose stored corners
  // are bitwise the mesh's and usable; then marks the prims and records the block's bounds. The index triples and
  // then the corners are gathered (two rounds of independent loads, so the cache misses of all lanes overlap).
  // `marking` tells the slow path that only the marking (a prim repeated inside the block) failed.
  bool check_block_fast(const TriangleBlock<W>& blk, bool& marking, std::size_t& stored_lanes, BlockBox& box) {
    using VI = simd::vint<W>;
    const std::size_t tris = mesh_.triangle_count();
    if (tris == 0 || !gathers_fit_) return check_block_scalar(blk, marking, stored_lanes, box);
    const VI prim = simd::load_int<W>(blk.prim);
    const auto used = prim != VI(-1);  // invalid_prim
    // prim < tris as unsigned 32-bit numbers: both biased by 2^31, compared signed.
    const VI bias(std::numeric_limits<std::int32_t>::min());
    const auto in_range = (prim ^ bias) < VI(static_cast<std::int32_t>(static_cast<std::uint32_t>(tris) ^ 0x80000000u));
    if (xsimd::any(used && !in_range)) return false;
    const VI corner_at = xsimd::select(in_range, prim, VI(0)) * VI(3);  // padding lanes read triangle 0, ignored
    const std::uint32_t* indices = mesh_.indices().data();
    const auto* positions = reinterpret_cast<const std::uint32_t*>(mesh_.positions().data());
    VI vertex_at[3];
    for (int c = 0; c < 3; ++c) vertex_at[c] = simd::gather_int<W>(indices + c, corner_at) * VI(3);
    // A lane is bad when a stored coordinate differs bitwise from the mesh's or the mesh's is not usable (NaN, inf
    // or beyond max_coordinate: |bits| > max_bits).
    const VI abs_mask(0x7FFFFFFF), max_bits(static_cast<std::int32_t>(bits_of(max_coordinate)));
    const float* stored[9] = {blk.v0_x, blk.v0_y, blk.v0_z, blk.v1_x, blk.v1_y, blk.v1_z, blk.v2_x, blk.v2_y, blk.v2_z};
    VI differs(0);
    auto unusable = (VI(0) != VI(0));
    for (int c = 0; c < 3; ++c)
      for (int a = 0; a < 3; ++a) {
        const VI mesh_bits = simd::gather_int<W>(positions + a, vertex_at[c]);
        differs |= mesh_bits ^ simd::as_int<W>(simd::load<W>(stored[3 * c + a]));
        unusable = unusable || (mesh_bits & abs_mask) > max_bits;
      }
    if (xsimd::any(used && ((differs != VI(0)) || unusable))) return false;
    alignas(64) std::uint32_t p[W];
    simd::store_int<W>(p, prim);
    return mark_prims(p, marking, stored_lanes) && (box = bounds_of(blk), true);
  }

  // The exact bounds of the block's stored lanes (padding lanes excluded): lane-wise minima and maxima, reduced.
  // Called only after the lanes' corners were found usable (no NaN).
  static BlockBox bounds_of(const TriangleBlock<W>& blk) {
    using VF = simd::vfloat<W>;
    const auto used = simd::as_fmask<W>(simd::load_int<W>(blk.prim) != simd::vint<W>(-1));  // not invalid_prim
    const auto lo = [&](const float* a, const float* b, const float* c) {
      return simd::reduce_min<W>(simd::select<W>(used, simd::min<W>(simd::min<W>(simd::load<W>(a), simd::load<W>(b)), simd::load<W>(c)), VF(inf)));
    };
    const auto hi = [&](const float* a, const float* b, const float* c) {
      return simd::reduce_max<W>(simd::select<W>(used, simd::max<W>(simd::max<W>(simd::load<W>(a), simd::load<W>(b)), simd::load<W>(c)), VF(-inf)));
    };
    return {{lo(blk.v0_x, blk.v1_x, blk.v2_x), lo(blk.v0_y, blk.v1_y, blk.v2_y), lo(blk.v0_z, blk.v1_z, blk.v2_z)},
            {hi(blk.v0_x, blk.v1_x, blk.v2_x), hi(blk.v0_y, blk.v1_y, blk.v2_y), hi(blk.v0_z, blk.v1_z, blk.v2_z)}};
  }

  // The lane-by-lane check of a block the fast path rejected; always throws. Before marking no prim of the block
  // is marked yet, so a marked prim was stored by an earlier block; during marking only repeats inside the block
  // remain possible.
  [[noreturn]] void check_block_slow(std::size_t b, bool marking) {
    const TriangleBlock<W>& blk = blocks_[b];
    for (int k = 0; k < W; ++k) {
      const std::uint32_t p = blk.prim[k];
      if (p == invalid_prim) continue;
      const std::string lane = "block " + std::to_string(b) + " lane " + std::to_string(k);
      if (p >= mesh_.triangle_count())
        walk_.fail(lane + ": prim id " + std::to_string(p) + " >= triangle count " +
                   std::to_string(mesh_.triangle_count()));
      bool repeated = !marking && prim_seen_.test(p);
      for (int i = 0; i < k; ++i) repeated |= blk.prim[i] == p;
      if (repeated) walk_.fail(lane + ": prim " + std::to_string(p) + " stored twice");
      const Triangle t = mesh_.triangle(p);
      const Vec3 stored[3] = {{blk.v0_x[k], blk.v0_y[k], blk.v0_z[k]},
                              {blk.v1_x[k], blk.v1_y[k], blk.v1_z[k]},
                              {blk.v2_x[k], blk.v2_y[k], blk.v2_z[k]}};
      const Vec3 source[3] = {t.v0, t.v1, t.v2};
      for (int c = 0; c < 3; ++c)
        if (bits_of(stored[c].x) != bits_of(source[c].x) || bits_of(stored[c].y) != bits_of(source[c].y) ||
            bits_of(stored[c].z) != bits_of(source[c].z))
          walk_.fail(lane + ": corners of prim " + std::to_string(p) + " differ from the mesh");
      if (!mesh_.is_finite_triangle(p))
        walk_.fail(lane + ": prim " + std::to_string(p) + " has non-finite corners but is stored");
    }
    walk_.fail("block " + std::to_string(b) + ": rejected");  // unreachable: the fast path had a reason
  }

  const Mesh& mesh_;
  std::span<const TriangleBlock<W>> blocks_;
  BlockBox* boxes_;
  const Walk& walk_;
  BitSet prim_seen_;
  bool gathers_fit_;
  std::size_t stored_ = 0;     // check_one's count
  std::size_t announced_ = 0;  // check_one's last before_blocks(end)
};

// Where the tree walk gets each leaf block's bounds: from the parallel block pass's records, or by checking the
// block right then (one pass over the bytes, no scratch memory: fresh scratch pages cost more than the checks).
struct RecordedBoxes {
  std::span<const BlockBox> boxes;
  BlockBox operator()(std::size_t b) const { return boxes[b]; }
};
template <int W>
struct CheckedBoxes {
  BlockCheck<W>& check;
  const std::function<void(std::size_t)>& before_blocks;
  BlockBox operator()(std::size_t b) const { return check.check_one(b, before_blocks); }
};


// Whether every vertex is usable: one branch-free (vectorisable) pass over the coordinates' bits.
bool all_vertices_usable(std::span<const Vec3> positions) {
  const std::uint32_t max_bits = bits_of(max_coordinate);
  std::uint32_t unusable = 0;
  for (const Vec3& v : positions)
    unusable |= static_cast<std::uint32_t>((std::bit_cast<std::uint32_t>(v.x) & 0x7FFFFFFFu) > max_bits) |
                static_cast<std::uint32_t>((std::bit_cast<std::uint32_t>(v.y) & 0x7FFFFFFFu) > max_bits) |
                static_cast<std::uint32_t>((std::bit_cast<std::uint32_t>(v.z) & 0x7FFFFFFFu) > max_bits);
  return unusable == 0;
}

// Triangles with three usable corners: all of them when every vertex is usable (the common case, one pass over the
// vertices), otherwise from a pass over the vertices and one over the indices.
std::size_t count_finite_triangles(const Mesh& mesh) {
  const auto positions = mesh.positions();
  const auto indices = mesh.indices();
  if (all_vertices_usable(positions)) return mesh.triangle_count();
  BitSet usable(positions.size());
  for (std::size_t v = 0; v < positions.size(); ++v)
    if (is_usable(positions[v])) usable.test_and_set(v);
  std::size_t n = 0;
  for (std::size_t i = 0; i + 2 < indices.size(); i += 3)
    n += static_cast<unsigned>(usable.test(indices[i])) & static_cast<unsigned>(usable.test(indices[i + 1])) &
         static_cast<unsigned>(usable.test(indices[i + 2]));
  return n;
}

// Every stored prim is a distinct finite triangle (pass 1), so equal counts mean no finite triangle is missing.
void check_complete(const Mesh& mesh, std::size_t stored, const BitSet& seen, const Walk& walk,
                    std::size_t finite = SIZE_MAX) {
  if (finite == SIZE_MAX) finite = count_finite_triangles(mesh);
  if (stored == finite) return;
  for (std::size_t p = 0; p < mesh.triangle_count(); ++p)
    if (mesh.is_finite_triangle(p) && !seen.test(p)) walk.fail("prim " + std::to_string(p) + " is missing from the leaves");
  walk.fail("stored and finite triangle counts differ");  // unreachable: a missing prim exists
}

}  // namespace

template <int W>
void validate_bvh(const Mesh& mesh, std::span<const WideNode<W>> nodes, std::span<const TriangleBlock<W>> blocks,
                  const std::string& name, bool parallel, const std::function<void(std::size_t)>& before_blocks) {
  const Walk walk{name};
  if (nodes.empty()) {
    if (!blocks.empty()) walk.fail("no nodes but " + std::to_string(blocks.size()) + " blocks");
    for (std::size_t p = 0; p < mesh.triangle_count(); ++p)
      if (mesh.is_finite_triangle(p)) walk.fail("empty tree, but prim " + std::to_string(p) + " is finite");
    return;
  }
  if (nodes.size() > 0x7FFFFFFFull) walk.fail("more nodes than 31-bit child references can address");
  if (!parallel) {
    // One walk that checks each block when it reaches the block's leaf.
    BlockCheck<W> block_check(mesh, blocks, walk, false);
    TreeWalk<W, CheckedBoxes<W>>(nodes, blocks.size(), CheckedBoxes<W>{block_check, before_blocks}, walk).run();
    check_complete(mesh, block_check.stored(), block_check.prims_seen(), walk);
    return;
  }
  // The block pass in chunks on all threads (recording each block's bounds), beside the finite count; then the
  // tree walk over the recorded bounds. The outcome is decided here; when a block is bad, the message comes from
  // the one-thread validation, so it is the same for every thread count. (When every block is good, the walk
  // meets exactly the failures the one-thread walk meets, in the same order.)
  // Scratch for the block bounds, uninitialised: from the heap when small (reused memory), on huge pages when
  // large (fresh 4 KiB pages would cost more than the checks).
  const std::size_t scratch_bytes = blocks.size() * sizeof(BlockBox);
  std::unique_ptr<BlockBox[]> heap_boxes;
  std::unique_ptr<AlignedBuffer> huge_boxes;
  if (scratch_bytes >= AlignedBuffer::huge_threshold) huge_boxes = std::make_unique<AlignedBuffer>(scratch_bytes);
  else heap_boxes.reset(new BlockBox[blocks.size()]);
  BlockBox* boxes = huge_boxes ? reinterpret_cast<BlockBox*>(huge_boxes->data) : heap_boxes.get();
  BlockCheck<W> block_check(mesh, blocks, walk, true, boxes);
  std::atomic<std::size_t> stored{0};
  std::atomic<bool> blocks_bad{false};
  std::size_t finite = 0;
  parallel_invoke(
      [&] {
        parallel_for(blocks.size(), 2048, [&](std::size_t begin, std::size_t end) {
          if (blocks_bad.load(std::memory_order_relaxed)) return;
          const std::size_t n = block_check.run_range(begin, end);
          if (n == SIZE_MAX) blocks_bad.store(true, std::memory_order_relaxed);
          else stored.fetch_add(n, std::memory_order_relaxed);
        });
      },
      [&] { finite = count_finite_triangles(mesh); });
  if (blocks_bad.load()) {
    validate_bvh<W>(mesh, nodes, blocks, name, false, {});  // throws the one-thread message
    walk.fail("a block was rejected");                       // unreachable: the same checks fail on one thread
  }
  TreeWalk<W, RecordedBoxes>(nodes, blocks.size(), RecordedBoxes{std::span<const BlockBox>(boxes, blocks.size())},
                             walk)
      .run();
  check_complete(mesh, stored.load(), block_check.prims_seen(), walk, finite);
}

template void validate_bvh<4>(const Mesh&, std::span<const WideNode<4>>, std::span<const TriangleBlock<4>>,
                              const std::string&, bool, const std::function<void(std::size_t)>&);
template void validate_bvh<8>(const Mesh&, std::span<const WideNode<8>>, std::span<const TriangleBlock<8>>,
                              const std::string&, bool, const std::function<void(std::size_t)>&);

}  // namespace mq::detail
