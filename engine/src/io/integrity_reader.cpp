// Validation::integrity: one pass over the file that hashes each piece of a section and then checks it while it is
// in cache: the mesh indices, the BVH nodes in array order and the block lanes (bvh_integrity.hpp), or KdTreeScene's
// own checks. The BVH's blocks go to a second thread when the load may use two and the file is large enough; loading
// into memory, the first thread then also fetches block pieces from the back (PieceClaims).
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <exception>
#include <functional>
#include <optional>
#include <type_traits>
#include <vector>

#include "build/executor.hpp"
#include "bvh/bvh_scene.hpp"
#include "io/bvh_integrity.hpp"
#include "io/tree_reader.hpp"
#include "io/tree_sections.hpp"
#include "kdtree/kdtree_scene.hpp"

namespace mq::detail::tree_read {
namespace {

// Bytes fetched, hashed and checked at a time: a piece is still in the 1 MiB L2 when its check reads it.
constexpr std::size_t piece_bytes = std::size_t{256} << 10;

// The pieces of one section that two threads may fetch (memory mode, split loads): the thread that hashes and
// checks the section takes them front to back, a helper that finished its own sections fetches from the back until
// the two meet. Each piece is fetched exactly once, by whichever thread claims it first; the front thread waits only
// for a piece the helper is fetching at that moment.
class PieceClaims {
 public:
  explicit PieceClaims(std::size_t pieces) : state_(pieces) {}
  /// The front thread: piece i holds the file's bytes on return (fetched here with `fetch()` unless the helper
  /// claimed it first). Throws what fetch throws.
  template <class Fetch>
  void take(std::size_t i, Fetch&& fetch) {
    if (i == 0) started_.store(true, std::memory_order_relaxed);
    std::uint8_t expected = free_;
    if (state_[i].compare_exchange_strong(expected, fetching_, std::memory_order_acquire)) {
      fetch();  // a failure leaves the piece claimed: the helper stops at it, the load fails with this error
      state_[i].store(ready_, std::memory_order_release);
      return;
    }
    while ((expected = state_[i].load(std::memory_order_acquire)) == fetching_) state_[i].wait(fetching_);
    if (expected != ready_) fetch();  // the helper's fetch failed: fetching here throws the read error
  }
  /// The helper: fetches pieces from the back with `fetch(i)` until it reaches one the front thread claimed. Does
  /// nothing when the front thread has not started (it runs later on this thread: fetching ahead of it here would
  /// only take the pieces out of cache order).
  template <class Fetch>
  void help(Fetch&& fetch) {
    if (!started_.load(std::memory_order_relaxed)) return;
    for (std::size_t i = state_.size(); i-- > 0;) {
      std::uint8_t expected = free_;
      if (!state_[i].compare_exchange_strong(expected, fetching_, std::memory_order_acquire)) return;
      try {
        fetch(i);
      } catch (...) {
        state_[i].store(failed_, std::memory_order_release);
        state_[i].notify_all();
        throw;
      }
      state_[i].store(ready_, std::memory_order_release);
      state_[i].notify_all();
    }
  }

 private:
  static constexpr std::uint8_t free_ = 0, fetching_ = 1, ready_ = 2, failed_ = 3;
  std::vector<std::atomic<std::uint8_t>> state_;
  std::atomic<bool> started_{false};
};

// One thread's share of an integrity-level load: its sections front to back in pieces, each piece fetched (memory
// mode), hashed and then checked while in cache. The first structural error is kept and later checks are skipped,
// but the hashing goes on, so parse_integrity can prefer a checksum mismatch (the same error on every thread count).
class IntegrityPass {
 public:
  IntegrityPass(const FileBytes& file, const FileHeader& h, std::uint64_t* sums)
      : file_(file), h_(h), sums_(sums) {}

  /// Table entry i; check(first, end) is called for consecutive element ranges covering the section.
  /// With `claims` (pieces(i) of them), a helper thread may fetch some of the pieces (PieceClaims).
  template <class Check>
  void section(std::uint32_t i, Check&& check, PieceClaims* claims = nullptr) {
    const SectionEntry& e = h_.sections[i];
    const std::size_t per_piece = elements_per_piece(e);
    tf::IncrementalChecksum sum(file_.bytes.data() + e.offset, e.count * e.element_bytes);
    for (std::size_t first = 0; first < e.count; first += per_piece) {
      const std::size_t end = std::min<std::size_t>(e.count, first + per_piece);
      auto fetch = [&] { file_.ensure_range(e.offset + first * e.element_bytes, e.offset + end * e.element_bytes); };
      if (claims != nullptr) claims->take(first / per_piece, fetch);
      else fetch();
      if (verify_checksums) sum.advance_to(end * e.element_bytes);
      then([&] { check(first, end); });
    }
    if (verify_checksums) sums_[i] = sum.digest();
  }
  /// Elements per piece of a section, and the number of pieces.
  static std::size_t elements_per_piece(const SectionEntry& e) {
    return std::max<std::size_t>(1, piece_bytes / e.element_bytes);
  }
  static std::size_t pieces(const SectionEntry& e) {
    return (e.count + elements_per_piece(e) - 1) / elements_per_piece(e);
  }
  /// Table entry i, hashed only.
  void section(std::uint32_t i) {
    section(i, [](std::size_t, std::size_t) {});
  }
  /// Runs `check` unless an earlier one failed; keeps its mq::Error.
  template <class Check>
  void then(Check&& check) {
    if (error) return;
    try {
      check();
    } catch (const Error&) {
      error = std::current_exception();
    }
  }

  std::exception_ptr error;

 private:
  const FileBytes& file_;
  const FileHeader& h_;
  std::uint64_t* sums_;
};

// Which table entry holds each section kind (the kinds are 1..7; check_table admitted only known kinds).
struct SectionIndex {
  std::uint32_t of[8];
  explicit SectionIndex(const FileHeader& h) {
    std::fill(std::begin(of), std::end(of), UINT32_MAX);
    for (std::uint32_t i = 0; i < h.section_count; ++i) of[h.sections[i].kind] = i;
  }
  std::uint32_t operator[](SectionKind k) const { return of[static_cast<std::uint32_t>(k)]; }
};

// Runs `a` and `b` on two threads; a failed read (memory mode: the file shrank) that ended either pass early is
// rethrown once both are done.
template <class A, class B>
void side_by_side(A&& a, B&& b) {
  std::exception_ptr read_error[2];
  parallel_invoke(
      [&] {
        try {
          a();
        } catch (...) {
          read_error[0] = std::current_exception();
        }
      },
      [&] {
        try {
          b();
        } catch (...) {
          read_error[1] = std::current_exception();
        }
      });
  for (const std::exception_ptr& e : read_error)
    if (e) std::rethrow_exception(e);
}

// One integrity-level load: the passes over the sections (run), then the errors in the order of preference of
// every level (padding, checksums in table order, structure) and the Scene (finish).
class IntegrityLoad {
 public:
  IntegrityLoad(const FileBytes& file, const FileHeader& h, const Reader& r)
      : file_(file), h_(h), r_(r), at_(h), mesh_pass_(file, h, sums_), blocks_pass_(file, h, sums_) {}

  /// BVH: the mesh and the nodes (checked in array order) on this thread, the block lanes on a second one when
  /// `split`; returns the Scene maker.
  template <int W>
  std::function<Scene()> run_bvh(bool split) {
    const auto nodes = require_section<WideNode<W>>(file_.bytes, h_, SectionKind::bvh_nodes, r_);
    const auto blocks = require_section<TriangleBlock<W>>(file_.bytes, h_, SectionKind::bvh_blocks, r_);
    auto mesh_and_nodes = [&] {
      run_mesh();
      BvhTreeCheck<W> tree(nodes, blocks.size(), r_.name);
      mesh_pass_.section(at_[SectionKind::bvh_nodes], [&](std::size_t first, std::size_t end) { tree.check(first, end); });
      mesh_pass_.then([&] { tree.finish(); });
    };
    // Memory mode, split: the thread of the mesh and nodes then fetches block pieces from the back.
    const SectionEntry& blocks_entry = h_.sections[at_[SectionKind::bvh_blocks]];
    std::optional<PieceClaims> claims;
    if (split && file_.fetch_range) claims.emplace(IntegrityPass::pieces(blocks_entry));
    auto block_lanes = [&] {
      auto lanes = [&](std::size_t first, std::size_t end) {
        validate_bvh_blocks<W>(blocks, first, end, h_.triangle_count, r_.name);
      };
      blocks_pass_.section(at_[SectionKind::bvh_blocks], lanes, claims ? &*claims : nullptr);
    };
    auto help_blocks = [&] {
      const std::size_t per_piece = IntegrityPass::elements_per_piece(blocks_entry);
      claims->help([&](std::size_t piece) {
        const std::size_t first = piece * per_piece, end = std::min<std::size_t>(blocks_entry.count, first + per_piece);
        file_.ensure_range(blocks_entry.offset + first * blocks_entry.element_bytes,
                           blocks_entry.offset + end * blocks_entry.element_bytes);
      });
    };
    auto mesh_nodes_then_help = [&] {
      mesh_and_nodes();
      if (claims) help_blocks();
    };
    if (split) side_by_side(mesh_nodes_then_help, block_lanes);
    else mesh_and_nodes(), block_lanes();
    return [this, nodes, blocks] {
      BvhArrays<W> arrays{nodes, blocks, file_.owner, options_of(h_), h_.build_seconds};
      return Scene(std::make_shared<const BvhScene<W>>(std::move(*mesh_), std::move(arrays)));
    };
  }

  /// Naive, bbox, KD-tree: every section on this thread; the KD-tree's structure is checked by KdTreeScene itself.
  std::function<Scene()> run_other() {
    run_mesh();
    for (std::uint32_t i = 0; i < h_.section_count; ++i)
      if (i != at_[SectionKind::positions] && i != at_[SectionKind::indices]) mesh_pass_.section(i);
    return [this] {
      const Structure s = static_cast<Structure>(h_.structure);
      BuildOptions o = options_of(h_);
      o.structure = s;
      if (s == Structure::naive) return Scene(make_naive_scene(std::move(*mesh_), o));
      if (s == Structure::bbox) return Scene(make_bbox_scene(std::move(*mesh_), o));
      const auto bounds = require_section<Aabb>(file_.bytes, h_, SectionKind::kd_bounds, r_);
      if (bounds.size() != 1) r_.fail("section kd_bounds must hold exactly one box");
      KdTreeArrays arrays{require_section<KdNode>(file_.bytes, h_, SectionKind::kd_nodes, r_),
                          require_section<std::uint32_t>(file_.bytes, h_, SectionKind::kd_prims, r_), bounds[0],
                          file_.owner, options_of(h_), h_.build_seconds};
      try {
        return Scene(std::make_shared<const KdTreeScene>(std::move(*mesh_), std::move(arrays)));
      } catch (const Error& e) {
        r_.fail(std::string("invalid KD-tree: ") + e.what());
      }
    };
  }

  /// After run_*: fetches and checks the padding, compares the checksums, rethrows the first structural error.
  void check_results() {
    for (const auto& [from, to] : padding_gaps(file_.bytes.size(), h_)) file_.ensure_range(from, to);
    if (file_.fetched_all) file_.fetched_all();
    check_padding(file_.bytes, h_, r_);
    if (verify_checksums)
      for (std::uint32_t i = 0; i < h_.section_count; ++i)
        if (sums_[i] != h_.sections[i].checksum) fail_checksum(h_, i, r_);
    if (mesh_pass_.error) std::rethrow_exception(mesh_pass_.error);
    if (blocks_pass_.error) std::rethrow_exception(blocks_pass_.error);
  }

 private:
  // The positions and indices, then the mesh over them (Mesh::borrow checks every index < vertex count).
  void run_mesh() {
    mesh_pass_.section(at_[SectionKind::positions]);
    mesh_pass_.section(at_[SectionKind::indices]);
    mesh_pass_.then([&] {
      try {
        mesh_ = Mesh::borrow(file_.owner, require_section<Vec3>(file_.bytes, h_, SectionKind::positions, r_),
                             require_section<std::uint32_t>(file_.bytes, h_, SectionKind::indices, r_));
      } catch (const Error& e) {
        r_.fail(std::string("section indices: ") + e.what());
      }
    });
  }

  const FileBytes& file_;
  const FileHeader& h_;
  const Reader& r_;
  const SectionIndex at_;
  std::uint64_t sums_[tf::max_sections] = {};
  IntegrityPass mesh_pass_, blocks_pass_;
  std::optional<Mesh> mesh_;
};

}  // namespace

Scene parse_integrity(const FileBytes& file, const FileHeader& h, const Reader& r, int threads) {
  const Structure s = static_cast<Structure>(h.structure);
  const std::uint32_t sections_needed = s == Structure::bvh ? 4 : s == Structure::kdtree ? 5 : 2;
  if (h.section_count != sections_needed)
    r.fail(std::string(to_string(s)) + " tree file needs exactly " + n2s(sections_needed) + " sections, has " +
           n2s(h.section_count));
  const auto positions = require_section<Vec3>(file.bytes, h, SectionKind::positions, r);
  const auto indices = require_section<std::uint32_t>(file.bytes, h, SectionKind::indices, r);
  if (positions.size() != h.vertex_count || indices.size() / 3 != h.triangle_count || indices.size() % 3 != 0)
    r.fail("mesh sections disagree with the header's vertex/triangle counts");
  if (s == Structure::bvh && h.block_width != h.node_width)
    r.fail("block width " + n2s(h.block_width) + " != node width " + n2s(h.node_width));
  const int force = integrity_split_override.load();
  const bool split = resolve_threads(threads) >= 2 && force != 1 &&
                     (force == 2 || file.bytes.size() >= integrity_split_bytes);
  IntegrityLoad load(file, h, r);
  const std::function<Scene()> finish = s != Structure::bvh ? load.run_other()
                                        : h.node_width == 4 ? load.run_bvh<4>(split)
                                                            : load.run_bvh<8>(split);
  load.check_results();
  return finish();
}

}  // namespace mq::detail::tree_read
