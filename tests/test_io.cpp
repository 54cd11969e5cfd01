// Tree files: round trip, and every kind of damage (truncation at every byte, bit flips, versions, garbage,
// structurally invalid trees with valid checksums) is an mq::Error before any query can run, at both validation
// levels; crafted trees (checksums recomputed) that only the full proof rejects either load at the integrity level
// and then answer every query safely, or are rejected.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

#include "../fuzz/tree_query_check.hpp"
#include "bvh/bvh_scene.hpp"
#include "io/bvh_validation.hpp"
#include "io/tree_format.hpp"
#include "io/tree_reader.hpp"
#include "meshquery/meshquery.hpp"
#include "support/scenes.hpp"
#include "support/scratch.hpp"
#include "support/width.hpp"

using mq::test::Width;

namespace {

namespace fs = std::filesystem;
namespace tf = mq::detail::tree_file;
using Bytes = std::vector<std::byte>;

fs::path scratch(const std::string& name) { return mq::test::scratch_path(name); }

// A valid W-wide BVH built by hand (independent of the engine's builder): leaves of up to two blocks of W
// consecutive prims, grouped W at a time, with exact bounds. Nodes in pre-order, so nodes[0] is the root.
template <int W>
struct HandBvh {
  std::vector<mq::detail::WideNode<W>> nodes;
  std::vector<mq::detail::TriangleBlock<W>> blocks;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> leaves;  // first block, count
  std::vector<mq::Aabb> leaf_box;

  static mq::Aabb tri_box(const mq::Triangle& t) {
    mq::Aabb b;
    b.grow(t.v0), b.grow(t.v1), b.grow(t.v2);
    return b;
  }

  explicit HandBvh(const mq::Mesh& mesh) {
    for (std::size_t p = 0; p < mesh.triangle_count(); p += W) {
      mq::detail::TriangleBlock<W> b{};
      for (int k = 0; k < W; ++k) {
        const std::size_t q = p + k < mesh.triangle_count() ? p + k : p;
        const mq::Triangle t = mesh.triangle(q);
        b.v0_x[k] = t.v0.x, b.v0_y[k] = t.v0.y, b.v0_z[k] = t.v0.z;
        b.v1_x[k] = t.v1.x, b.v1_y[k] = t.v1.y, b.v1_z[k] = t.v1.z;
        b.v2_x[k] = t.v2.x, b.v2_y[k] = t.v2.y, b.v2_z[k] = t.v2.z;
        b.prim[k] = p + k < mesh.triangle_count() ? static_cast<std::uint32_t>(p + k) : mq::invalid_prim;
      }
      blocks.push_back(b);
    }
    for (std::uint32_t b = 0; b < blocks.size(); b += 2) {
      const std::uint32_t n = std::min<std::uint32_t>(2, static_cast<std::uint32_t>(blocks.size()) - b);
      mq::Aabb box;
      for (std::uint32_t k = b * W; k < (b + n) * W && k < mesh.triangle_count(); ++k) box.grow(tri_box(mesh.triangle(k)));
      leaves.emplace_back(b, n);
      leaf_box.push_back(box);
    }
    if (!leaves.empty()) build(0, leaves.size());
  }

  // Node over leaves [begin, end); returns its bounds.
  mq::Aabb build(std::size_t begin, std::size_t end) {
    const std::size_t self = nodes.size();
    nodes.emplace_back();
    auto& init = nodes[self];
    for (int j = 0; j < W; ++j) {
      init.lo_x[j] = init.lo_y[j] = init.lo_z[j] = mq::inf;
      init.hi_x[j] = init.hi_y[j] = init.hi_z[j] = -mq::inf;
      init.child[j] = mq::detail::ChildRef::empty;
    }
    const std::size_t n = end - begin;
    const std::size_t per_lane = n <= W ? 1 : (n + W - 1) / W;
    mq::Aabb total;
    int lane = 0;
    for (std::size_t s = begin; s < end; s += per_lane, ++lane) {
      const std::size_t e = std::min(end, s + per_lane);
      mq::Aabb box;
      std::uint32_t ref;
      if (e - s == 1) {
        box = leaf_box[s];
        ref = mq::detail::ChildRef::make_leaf(leaves[s].first, leaves[s].second);
      } else {
        ref = mq::detail::ChildRef::make_inner(static_cast<std::uint32_t>(nodes.size()));
        box = build(s, e);
      }
      auto& node = nodes[self];
      node.lo_x[lane] = box.lo.x, node.lo_y[lane] = box.lo.y, node.lo_z[lane] = box.lo.z;
      node.hi_x[lane] = box.hi.x, node.hi_y[lane] = box.hi.y, node.hi_z[lane] = box.hi.z;
      node.child[lane] = ref;
      total.grow(box);
    }
    return total;
  }
};

template <int W>
mq::Scene hand_scene(const mq::Mesh& mesh) {
  auto hb = std::make_shared<HandBvh<W>>(mesh);
  mq::detail::BvhArrays<W> arrays{hb->nodes, hb->blocks, hb, mq::BuildOptions{}, 0.25};
  arrays.options.width = W;
  return mq::Scene(std::make_shared<const mq::detail::BvhScene<W>>(mesh, std::move(arrays)));
}

tf::FileHeader header_of(const Bytes& b) {
  tf::FileHeader h;
  std::memcpy(&h, b.data(), sizeof(h));
  return h;
}

// Recomputes every checksum after a deliberate edit, so the loader's structural checks are what must catch it.
void reseal(Bytes& b) {
  tf::FileHeader h = header_of(b);
  for (std::uint32_t i = 0; i < h.section_count && i < tf::max_sections; ++i) {
    const tf::SectionEntry& e = h.sections[i];
    if (e.offset <= b.size() && e.count <= (b.size() - e.offset) / std::max(1u, e.element_bytes))
      h.sections[i].checksum = tf::checksum(b.data() + e.offset, e.count * e.element_bytes);
  }
  h.header_checksum = 0;
  h.header_checksum = tf::checksum(&h, sizeof(h));
  std::memcpy(b.data(), &h, sizeof(h));
}

// Edits the elements of one section in place: they are copied out into properly aligned storage, edited, and
// copied back (a std::vector<std::byte> guarantees no 64-byte alignment, and nodes are alignas(64), so pointing a
// Node* into the bytes is undefined behaviour; GCC then moves whole nodes with aligned vector instructions).
template <class T, class Edit>
void edit_section(Bytes& b, tf::SectionKind kind, Edit edit) {
  const tf::FileHeader h = header_of(b);
  for (std::uint32_t i = 0; i < h.section_count; ++i) {
    const tf::SectionEntry& e = h.sections[i];
    if (e.kind != static_cast<std::uint32_t>(kind)) continue;
    REQUIRE(e.element_bytes == sizeof(T));
    REQUIRE(e.offset + e.count * sizeof(T) <= b.size());
    std::vector<T> elements(e.count);
    std::memcpy(elements.data(), b.data() + e.offset, e.count * sizeof(T));
    edit(std::span<T>(elements));
    std::memcpy(b.data() + e.offset, elements.data(), e.count * sizeof(T));
    return;
  }
  FAIL("no such section");
}

std::string load_error_with(const Bytes& b, int threads, mq::Validation validation = mq::Validation::full) {
  try {
    (void)mq::load_scene_from_memory(b, "t.tree", {.validation = validation, .threads = threads});
  } catch (const mq::Error& e) {
    return e.what();
  }
  return "";
}

struct LoadErrors {
  std::string full, integrity;  ///< empty when the load succeeds
  bool both_reject() const { return !full.empty() && !integrity.empty(); }
};

// The errors at both levels. Full: one thread and two (checksums beside the structural checks) must agree, with the
// block check on SIMD gathers and on its plain-loads path (mq::detail::block_loads_override). Integrity: one thread,
// two splitting the work (mq::detail::integrity_split_override = 2) and two not splitting must agree; it accepts
// whatever full accepts, and a tree it accepts then runs every query kind (nothing may crash, answers unchecked).
LoadErrors load_errors(const Bytes& b) {
  const std::string one = load_error_with(b, 1), two = load_error_with(b, 2);
  CHECK_MESSAGE(one == two, "1 thread: '" << one << "', 2 threads: '" << two << "'");
  for (int loads : {2}) {  // the block check's plain-loads path, otherwise taken only for huge meshes
    mq::detail::block_loads_override = loads;
    const std::string forced_one = load_error_with(b, 1), forced_two = load_error_with(b, 2);
    mq::detail::block_loads_override = 0;
    CHECK_MESSAGE(forced_one == one, "block loads " << loads << ", 1 thread: '" << forced_one << "' vs '" << one << "'");
    CHECK_MESSAGE(forced_two == one, "block loads " << loads << ", 2 threads: '" << forced_two << "' vs '" << one << "'");
  }
  const std::string integrity = load_error_with(b, 1, mq::Validation::integrity);
  for (int split : {1, 2}) {
    mq::detail::integrity_split_override = split;
    const std::string two_threads = load_error_with(b, 2, mq::Validation::integrity);
    mq::detail::integrity_split_override = 0;
    CHECK_MESSAGE(two_threads == integrity, "integrity, 2 threads (split " << split << "): '" << two_threads
                                                                           << "' vs 1 thread: '" << integrity << "'");
  }
  CHECK_MESSAGE((one.empty() <= integrity.empty()), "full accepts, integrity rejects: '" << integrity << "'");
  if (integrity.empty())
    (void)mq_fuzz::exercise_queries(
        mq::load_scene_from_memory(b, "t.tree", {.validation = mq::Validation::integrity, .threads = 1}));
  return {one, integrity};
}

// The full-level error (see load_errors, which also runs the integrity level).
std::string load_error(const Bytes& b) { return load_errors(b).full; }

template <int W>
const mq::detail::BvhArrays<W>& arrays_of(const mq::Scene& s) {
  return dynamic_cast<const mq::detail::BvhScene<W>&>(s.impl()).arrays();
}

template <class T>
bool same_bytes(std::span<const T> a, std::span<const T> b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size_bytes()) == 0);
}

}  // namespace

TEST_CASE_TEMPLATE("io: save -> load is bitwise identical (mmap, memory, bytes)", T, Width<4>, Width<8>) {
  constexpr int W = T::value;
  const mq::Mesh mesh = mq::test::random_soup(7, 300);
  const mq::Scene original = hand_scene<W>(mesh);
  const fs::path path = scratch("round_" + std::to_string(W) + ".tree");
  mq::save_scene(original, path.string());
  CHECK(mq::is_tree_file(path.string()));
  for (const mq::Scene& loaded : {mq::load_scene(path.string(), mq::LoadMode::mmap),
                                  mq::load_scene(path.string(), mq::LoadMode::memory),
                                  mq::load_scene_from_memory(mq::serialize_scene(original))}) {
    REQUIRE(loaded.structure() == mq::Structure::bvh);
    REQUIRE(loaded.width() == W);
    CHECK(same_bytes(loaded.mesh().positions(), mesh.positions()));
    CHECK(same_bytes(loaded.mesh().indices(), mesh.indices()));
    CHECK(same_bytes(arrays_of<W>(loaded).nodes, arrays_of<W>(original).nodes));
    CHECK(same_bytes(arrays_of<W>(loaded).blocks, arrays_of<W>(original).blocks));
    CHECK(arrays_of<W>(loaded).build_seconds == 0.0);  // not recorded: the same tree gives the same bytes
    CHECK(mq::serialize_scene(loaded) == mq::serialize_scene(original));
  }
  const mq::TreeFileInfo info = mq::read_tree_info(path.string());
  CHECK(info.version == mq::tree_format_version);
  CHECK(info.width == W);
  CHECK(info.triangles == 300);
  CHECK(info.nodes == arrays_of<W>(original).nodes.size());
  CHECK(info.triangle_hash == mq::triangle_hash(mesh));
  CHECK(info.file_bytes == fs::file_size(path));
  for (const auto& entry : fs::directory_iterator(path.parent_path()))  // the atomic write left no temporary
    CHECK(entry.path().string().find(".tmp-") == std::string::npos);
}

TEST_CASE("io: a tree truncated at every byte offset is rejected") {
  const Bytes full = mq::serialize_scene(hand_scene<4>(mq::test::random_soup(3, 12)));
  REQUIRE(full.size() < 8192);
  for (std::size_t n = 0; n < full.size(); ++n) {
    const Bytes cut(full.begin(), full.begin() + static_cast<std::ptrdiff_t>(n));
    CHECK_MESSAGE(load_errors(cut).both_reject(), "truncated to " << n << " bytes loaded");
  }
  Bytes longer = full;
  longer.push_back(std::byte{0});
  const LoadErrors trailing = load_errors(longer);
  CHECK(trailing.full.find("trailing") != std::string::npos);
  CHECK(trailing.integrity.find("trailing") != std::string::npos);
  // Through the file paths too (a sample of offsets).
  for (std::size_t n : {std::size_t{0}, std::size_t{7}, std::size_t{383}, full.size() / 2, full.size() - 1}) {
    const fs::path p = scratch("cut.tree");
    std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(full.data()), static_cast<std::streamsize>(n));
    for (mq::Validation v : {mq::Validation::integrity, mq::Validation::full})
      for (mq::LoadMode mode : {mq::LoadMode::mmap, mq::LoadMode::memory})
        for (int threads : {1, 2})
          CHECK_THROWS_AS((void)mq::load_scene(p.string(), {.mode = mode, .validation = v, .threads = threads}),
                          mq::Error);
  }
}

TEST_CASE("io: every single flipped bit is rejected") {
  const Bytes full = mq::serialize_scene(hand_scene<4>(mq::test::random_soup(5, 10)));
  for (std::size_t i = 0; i < full.size(); ++i)
    for (int bit = 0; bit < 8; ++bit) {
      Bytes b = full;
      b[i] ^= std::byte(1u << bit);
      CHECK_MESSAGE(load_errors(b).both_reject(), "flipping bit " << bit << " of byte " << i << " went unnoticed");
    }
}

TEST_CASE("io: older and newer versions, the other byte order and garbage are rejected with a message") {
  const Bytes full = mq::serialize_scene(hand_scene<8>(mq::test::random_soup(5, 40)));
  for (std::uint32_t v : {0u, mq::tree_format_version + 1}) {
    Bytes b = full;
    tf::FileHeader h = header_of(b);
    h.version = v;
    std::memcpy(b.data(), &h, sizeof(h));
    reseal(b);
    const LoadErrors e = load_errors(b);
    CHECK(e.full.find(v == 0 ? "older" : "newer") != std::string::npos);
    CHECK(e.integrity.find(v == 0 ? "older" : "newer") != std::string::npos);
  }
  Bytes swapped = full;
  tf::FileHeader h = header_of(swapped);
  h.endian = 0x04030201u;
  std::memcpy(swapped.data(), &h, sizeof(h));
  reseal(swapped);
  CHECK(load_errors(swapped).full.find("byte order") != std::string::npos);
  CHECK(load_errors(swapped).integrity.find("byte order") != std::string::npos);

  CHECK(load_errors({}).full.find("magic") != std::string::npos);
  CHECK(load_errors({}).integrity.find("magic") != std::string::npos);
  const std::string off = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";  // a mesh renamed to .tree
  Bytes text(off.size());
  std::memcpy(text.data(), off.data(), off.size());
  CHECK(load_errors(text).full.find("not a meshquery tree file") != std::string::npos);
  CHECK(load_errors(text).integrity.find("not a meshquery tree file") != std::string::npos);
  mq::test::Rng rng(9);
  for (int trial = 0; trial < 50; ++trial) {
    Bytes junk(rng.below(2000));
    for (std::byte& x : junk) x = std::byte(rng.below(256));
    if (trial % 2 == 0 && junk.size() >= 8) std::memcpy(junk.data(), tf::magic, 8);  // junk behind a valid magic
    CHECK(load_errors(junk).both_reject());
  }
  const fs::path mesh_path = scratch("renamed.tree");
  std::ofstream(mesh_path) << off;
  CHECK_FALSE(mq::is_tree_file(mesh_path.string()));
  CHECK_THROWS_WITH_AS((void)mq::load_scene(mesh_path.string()), doctest::Contains("renamed.tree"), mq::Error);
  CHECK_THROWS_WITH_AS((void)mq::load_scene(mesh_path.string(), {.validation = mq::Validation::full}),
                       doctest::Contains("renamed.tree"), mq::Error);
  CHECK_THROWS_AS((void)mq::load_scene(scratch("does_not_exist.tree").string()), mq::Error);
  CHECK_FALSE(mq::is_tree_file(scratch("does_not_exist.tree").string()));
}

TEST_CASE("io: structurally invalid trees with valid checksums are rejected") {
  using Node = mq::detail::WideNode<4>;
  using Block = mq::detail::TriangleBlock<4>;
  const Bytes full = mq::serialize_scene(hand_scene<4>(mq::test::random_soup(11, 200)));
  REQUIRE(load_error(full).empty());
  REQUIRE(header_of(full).sections[2].count > 2);  // a root with inner children
  // `expect` is in the full proof's error; `structural`: the integrity level rejects the edit with the same message,
  // otherwise (semantic: only the full proof can notice) it may load the tree, and load_errors queries it.
  constexpr bool structural = true, semantic = false;
  auto damaged = [&](auto edit, const char* expect, bool level) {
    Bytes b = full;
    edit(b);
    reseal(b);
    const LoadErrors e = load_errors(b);
    CHECK_MESSAGE(e.full.find(expect) != std::string::npos, "expected '" << expect << "', got '" << e.full << "'");
    if (level == structural)
      CHECK_MESSAGE(e.integrity.find(expect) != std::string::npos,
                    "integrity: expected '" << expect << "', got '" << e.integrity << "'");
  };
  // edit_nodes / edit_blocks: a damage as an edit of that section's elements.
  auto edit_nodes = [](auto edit) {
    return [edit](Bytes& b) { edit_section<Node>(b, tf::SectionKind::bvh_nodes, edit); };
  };
  auto edit_blocks = [](auto edit) {
    return [edit](Bytes& b) { edit_section<Block>(b, tf::SectionKind::bvh_blocks, edit); };
  };
  using Nodes = std::span<Node>;
  using Blocks = std::span<Block>;
  damaged(edit_nodes([](Nodes n) { n[0].child[0] = 9999; }), ">= node count", structural);
  damaged(edit_nodes([](Nodes n) { n[0].child[1] = n[0].child[0]; }), "referenced twice", structural);
  damaged(edit_nodes([](Nodes n) { n[1].child[0] = 0; }), "referenced twice", structural);  // cycle back to the root
  damaged(edit_nodes([](Nodes n) { n[1].child[0] = mq::detail::ChildRef::make_leaf(100000, 2); }), "exceed",
          structural);
  damaged(edit_nodes([](Nodes n) { n[0].hi_x[0] = n[0].lo_x[0]; }), "does not contain", semantic);
  damaged(edit_nodes([](Nodes n) { n[0].lo_y[1] = std::nanf(""); }), "NaN", structural);
  damaged(edit_nodes([](Nodes n) { n[0].child[3] = mq::detail::ChildRef::empty; }), "inverted", structural);
  damaged(edit_blocks([](Blocks k) { k[0].prim[0] = 200; }), "prim id", structural);
  damaged(edit_blocks([](Blocks k) { k[0].prim[1] = k[0].prim[0]; }), "stored twice", semantic);
  damaged(edit_blocks([](Blocks k) { k[1].v1_z[2] += 1.0f; }), "differ from the mesh", semantic);
  damaged(edit_blocks([](Blocks k) { k[7].v2_x[3] = -k[7].v2_x[3]; }), "block 7 lane 3: corners of prim", semantic);
  // Copies lane `from` of block a into lane `to` of block c, prim id and corners.
  auto copy_lane = [](const Block& a, int from, Block& c, int to) {
    c.prim[to] = a.prim[from];
    c.v0_x[to] = a.v0_x[from], c.v0_y[to] = a.v0_y[from], c.v0_z[to] = a.v0_z[from];
    c.v1_x[to] = a.v1_x[from], c.v1_y[to] = a.v1_y[from], c.v1_z[to] = a.v1_z[from];
    c.v2_x[to] = a.v2_x[from], c.v2_y[to] = a.v2_y[from], c.v2_z[to] = a.v2_z[from];
  };
  // The same prim in two blocks (with its corners, so only the repeat is wrong).
  damaged(edit_blocks([&](Blocks k) { copy_lane(k[0], 1, k[5], 2); }), "block 5 lane 2: prim 1 stored twice", semantic);
  {  // the same prim twice in one block, corners and all (the lane it replaced goes missing, so the counts agree)
    Bytes b = full;
    std::uint32_t twice = 0;
    edit_section<Block>(b, tf::SectionKind::bvh_blocks, [&](Blocks k) {
      copy_lane(k[2], 0, k[2], 1);
      twice = k[2].prim[0];
    });
    reseal(b);
    const std::string expect = "block 2 lane 1: prim " + std::to_string(twice) + " stored twice";
    const std::string e = load_errors(b).full;
    CHECK_MESSAGE(e.find(expect) != std::string::npos, "expected '" << expect << "', got '" << e << "'");
  }
  damaged(edit_blocks([](Blocks k) { k[3].prim[0] = mq::invalid_prim; }), "prim 12 is missing from the leaves",
          semantic);
  damaged([&](Bytes& b) {  // a non-finite triangle stored, its NaN corner identical in the mesh and the block
    edit_section<mq::Vec3>(b, tf::SectionKind::positions, [](std::span<mq::Vec3> v) { v[0].x = std::nanf(""); });
    edit_section<Block>(b, tf::SectionKind::bvh_blocks, [](Blocks k) { k[0].v0_x[0] = std::nanf(""); });
  }, "non-finite corners but is stored", structural);
  damaged([&](Bytes& b) {
    edit_section<std::uint32_t>(b, tf::SectionKind::indices, [](std::span<std::uint32_t> i) { i[5] = 1u << 30; });
  }, "index", structural);
  damaged([&](Bytes& b) {
    edit_section<mq::Vec3>(b, tf::SectionKind::positions, [](std::span<mq::Vec3> v) { v[0].x += 1.0f; });
  }, "differ from the mesh", semantic);
  damaged([&](Bytes& b) {
    tf::FileHeader h = header_of(b);
    h.sections[3].count += 1000000;  // a count far larger than the file: rejected before anything is allocated
    std::memcpy(b.data(), &h, sizeof(h));
  }, "past the end", structural);
  damaged([&](Bytes& b) {
    tf::FileHeader h = header_of(b);
    h.sections[1].offset = h.sections[0].offset;
    std::memcpy(b.data(), &h, sizeof(h));
  }, "overlap", structural);
  damaged([&](Bytes& b) {
    tf::FileHeader h = header_of(b);
    h.sections[2].element_bytes = 64;
    std::memcpy(b.data(), &h, sizeof(h));
  }, "element size", structural);
  damaged([&](Bytes& b) {  // fuzzer find: a BVH section in a naive file with element size 0 (division by zero)
    tf::FileHeader h = header_of(b);
    h.structure = static_cast<std::uint8_t>(mq::Structure::naive);
    h.node_width = 0;
    h.sections[2].element_bytes = 0;
    std::memcpy(b.data(), &h, sizeof(h));
  }, "not valid with node width 0", structural);
  damaged([&](Bytes& b) {
    tf::FileHeader h = header_of(b);
    h.node_width = 16;
    std::memcpy(b.data(), &h, sizeof(h));
  }, "width", structural);
  damaged([&](Bytes& b) {
    tf::FileHeader h = header_of(b);
    h.build_quality = 2;
    std::memcpy(b.data(), &h, sizeof(h));
  }, "unknown build quality 2", structural);
}

TEST_CASE("io: a fast (Morton-order) build round-trips with its quality") {
  const mq::Mesh mesh = mq::test::random_soup(8, 2000);
  const mq::Scene fast = mq::Scene::build(mesh, {.structure = mq::Structure::bvh, .width = 8,
                                                 .quality = mq::BuildQuality::fast});
  const fs::path path = scratch("fast.tree");
  mq::save_scene(fast, path.string());
  CHECK(mq::read_tree_info(path.string()).options.quality == mq::BuildQuality::fast);
  CHECK(mq::read_tree_info(path.string()).options.bins == 16);
  const std::vector<mq::Ray> rays = mq::test::random_rays(3, 300, mq::test::bounds(mesh));
  for (mq::LoadMode mode : {mq::LoadMode::mmap, mq::LoadMode::memory}) {
    // The full proof too: a fast tree's bounds and leaves are as exact as a standard one's.
    const mq::Scene loaded = mq::load_scene(path.string(), {.mode = mode, .validation = mq::Validation::full});
    CHECK(same_bytes(arrays_of<8>(loaded).nodes, arrays_of<8>(fast).nodes));
    CHECK(same_bytes(arrays_of<8>(loaded).blocks, arrays_of<8>(fast).blocks));
    CHECK(mq::serialize_scene(loaded) == mq::serialize_scene(fast));
    for (const mq::Ray& r : rays) CHECK(loaded.intersect(r).prim == fast.intersect(r).prim);
  }
  // A standard build records quality 0.
  const fs::path std_path = scratch("standard.tree");
  mq::save_scene(mq::Scene::build(mesh), std_path.string());
  CHECK(mq::read_tree_info(std_path.string()).options.quality == mq::BuildQuality::standard);
}

TEST_CASE("io: a failed load leaves the previous scene untouched") {
  const mq::Mesh mesh = mq::test::random_soup(2, 50);
  mq::Scene scene = hand_scene<8>(mesh);
  Bytes bad = mq::serialize_scene(scene);
  bad[bad.size() / 2] ^= std::byte{1};
  CHECK_THROWS_AS(scene = mq::load_scene_from_memory(bad), mq::Error);
  CHECK(scene.mesh().triangle_count() == 50);
  CHECK(same_bytes(arrays_of<8>(scene).nodes, std::span<const mq::detail::WideNode<8>>(HandBvh<8>(mesh).nodes)));
}

TEST_CASE("io: save_scene reports unwritable paths and leaves nothing behind") {
  const mq::Scene scene = hand_scene<4>(mq::test::random_soup(2, 5));
  CHECK_THROWS_WITH_AS(mq::save_scene(scene, scratch("no_such_dir/x.tree").string()), doctest::Contains("x.tree"),
                       mq::Error);
  CHECK_FALSE(fs::exists(scratch("no_such_dir")));
}

TEST_CASE("io: a checksum computed in pieces equals the one-shot checksum") {
  mq::test::Rng rng(21);
  for (std::size_t size : {std::size_t{0}, std::size_t{1}, std::size_t{100}, std::size_t{240}, std::size_t{241},
                           std::size_t{5000}, std::size_t{300000}}) {
    Bytes data(size);
    for (std::byte& x : data) x = std::byte(rng.below(256));
    const std::uint64_t whole = tf::checksum(data.data(), data.size());
    for (int trial = 0; trial < 4; ++trial) {
      tf::IncrementalChecksum pieces(data.data(), data.size());
      while (pieces.hashed() < size && rng.below(8) != 0) pieces.advance_to(pieces.hashed() + rng.below(70000));
      pieces.advance_to(0);  // going back is a no-op
      CHECK(pieces.digest() == whole);
      CHECK(pieces.hashed() == size);
    }
  }
}

namespace {

// A float that a crafted file might hold: ordinary, huge, tiny, infinite or NaN.
float hostile_float(mq::test::Rng& rng, float typical) {
  switch (rng.below(8)) {
    case 0: return mq::inf;
    case 1: return -mq::inf;
    case 2: return std::nanf("");
    case 3: return rng.uniform(-3.0e38f, 3.0e38f);
    case 4: return rng.uniform(-1e-30f, 1e-30f);
    case 5: return 0.0f;
    default: return typical * rng.uniform(-2.0f, 2.0f);
  }
}

// Rewrites random 32-bit words of a section: floats with hostile values, ids with in-range or hostile ones.
void mutate_words(Bytes& b, tf::SectionKind kind, mq::test::Rng& rng, int edits, std::uint32_t id_range) {
  const tf::FileHeader h = header_of(b);
  for (std::uint32_t i = 0; i < h.section_count; ++i) {
    const tf::SectionEntry& e = h.sections[i];
    if (e.kind != static_cast<std::uint32_t>(kind) || e.count == 0) continue;
    const std::size_t words = e.count * e.element_bytes / 4;
    for (int k = 0; k < edits; ++k) {
      std::byte* at = b.data() + e.offset + 4 * rng.below(words);
      std::uint32_t w;
      std::memcpy(&w, at, 4);
      if (rng.below(2) == 0) {
        float f;
        std::memcpy(&f, &w, 4);
        f = hostile_float(rng, std::isfinite(f) && std::abs(f) < 1e6f ? f : 1.0f);
        std::memcpy(&w, &f, 4);
      } else {
        const std::uint32_t choices[] = {static_cast<std::uint32_t>(rng.below(id_range + 1)), mq::invalid_prim,
                                         w ^ (1u << rng.below(32)), w + 1, w - 1, 0u};
        w = choices[rng.below(6)];
      }
      std::memcpy(at, &w, 4);
    }
  }
}

}  // namespace

TEST_CASE("io: crafted trees with valid checksums: the integrity level rejects them or every query runs safely") {
  // Random edits of nodes, blocks, KD-tree nodes, prims and bounds (hostile floats: inf, NaN, 3e38; ids: in range,
  // off by one, padding, flipped bits), checksums recomputed: what a malicious file can do. Integrity: rejected, or
  // loaded and every query kind runs (under the sanitizers: no report). Full: rejected, or answers like naive.
  const mq::Mesh mesh = mq::test::sphere(8, 12, 1.0f, {}, 0.05f);
  const std::uint32_t tris = static_cast<std::uint32_t>(mesh.triangle_count());
  int loaded_integrity = 0, loaded_full = 0, trials = 0;
  for (const mq::BuildOptions& o : {mq::BuildOptions{.width = 4}, mq::BuildOptions{.width = 8},
                                    mq::BuildOptions{.structure = mq::Structure::kdtree}}) {
    const Bytes full = mq::serialize_scene(mq::Scene::build(mesh, o));
    mq::test::Rng rng(77 + static_cast<std::uint64_t>(o.width));
    for (int trial = 0; trial < 150; ++trial) {
      Bytes b = full;
      const int edits = 1 + static_cast<int>(rng.below(6));
      if (o.structure == mq::Structure::bvh) {
        const tf::FileHeader h = header_of(b);
        const std::uint32_t nodes = static_cast<std::uint32_t>(h.sections[2].count);
        mutate_words(b, rng.below(2) == 0 ? tf::SectionKind::bvh_nodes : tf::SectionKind::bvh_blocks, rng, edits,
                     rng.below(2) == 0 ? tris : nodes);
      } else {
        const tf::SectionKind kinds[] = {tf::SectionKind::kd_nodes, tf::SectionKind::kd_prims, tf::SectionKind::kd_bounds};
        mutate_words(b, kinds[rng.below(3)], rng, edits, tris);
      }
      reseal(b);
      ++trials;
      mq::Scene scene;
      try {
        scene = mq::load_scene_from_memory(b, "crafted.tree", {.validation = mq::Validation::integrity, .threads = 1});
        ++loaded_integrity;
        (void)mq_fuzz::exercise_queries(scene);
      } catch (const mq::Error&) {
      }
      try {
        scene = mq::load_scene_from_memory(b, "crafted.tree", {.validation = mq::Validation::full, .threads = 1});
        ++loaded_full;
        CHECK(mq_fuzz::answers_like_naive(scene));
      } catch (const mq::Error&) {
      }
    }
  }
  MESSAGE(trials << " crafted trees: " << loaded_integrity << " loaded at the integrity level, " << loaded_full
                 << " at full");
  CHECK(loaded_integrity > loaded_full);  // the integrity level did load (and query) crafted trees
}

TEST_CASE("io: both levels load the same tree from a valid file, on every path") {
  const mq::Scene built = mq::Scene::build(mq::test::random_soup(4, 3000), mq::BuildOptions{.width = 8});
  const Bytes bytes = mq::serialize_scene(built);
  const fs::path path = scratch("levels.tree");
  mq::save_scene(built, path.string());
  for (int split : {0, 1, 2}) {
    mq::detail::integrity_split_override = split;
    for (mq::Validation v : {mq::Validation::integrity, mq::Validation::full})
      for (mq::LoadMode mode : {mq::LoadMode::mmap, mq::LoadMode::memory})
        for (int threads : {1, 2})
          CHECK(mq::serialize_scene(mq::load_scene(path.string(), {.mode = mode, .validation = v, .threads = threads})) ==
                bytes);
    CHECK(mq::serialize_scene(mq::load_scene_from_memory(bytes, "levels", {.threads = 2})) == bytes);
  }
  mq::detail::integrity_split_override = 0;
  CHECK(std::string(mq::to_string(mq::Validation::integrity)) == "integrity");
  CHECK(std::string(mq::to_string(mq::Validation::full)) == "full");
}

TEST_CASE("io: a valid tree whose nodes are not in pre-order loads at both levels") {
  // The integrity level checks nodes in array order and relies on children following their parents (the builder's
  // layout); for any other layout it falls back to walking the tree, so acceptance never depends on the layout.
  using Node = mq::detail::WideNode<8>;
  const mq::Mesh mesh = mq::test::random_soup(6, 900);
  const mq::Scene original = hand_scene<8>(mesh);
  Bytes b = mq::serialize_scene(original);
  const tf::FileHeader h = header_of(b);
  const std::uint32_t n = static_cast<std::uint32_t>(h.sections[2].count);
  REQUIRE(n > 3);
  const std::uint32_t x = 1, y = n - 1;  // swap two non-root nodes: now some child comes before its parent
  edit_section<Node>(b, tf::SectionKind::bvh_nodes, [&](std::span<Node> nodes) {
    std::swap(nodes[x], nodes[y]);
    for (Node& node : nodes)
      for (std::uint32_t& ref : node.child)
        if (mq::detail::ChildRef::is_inner(ref)) ref = ref == x ? y : ref == y ? x : ref;
  });
  reseal(b);
  const LoadErrors e = load_errors(b);
  CHECK_MESSAGE(e.full.empty(), e.full);
  CHECK_MESSAGE(e.integrity.empty(), e.integrity);
  CHECK(mq_fuzz::answers_like_naive(mq::load_scene_from_memory(b, "reordered", {.validation = mq::Validation::integrity})));
  // A cycle through the reordered nodes is still found by the fallback walk.
  edit_section<Node>(b, tf::SectionKind::bvh_nodes,
                     [&](std::span<Node> nodes) { nodes[y].child[0] = mq::detail::ChildRef::make_inner(0); });
  reseal(b);
  const LoadErrors cycle = load_errors(b);
  CHECK(cycle.full.find("referenced twice") != std::string::npos);
  CHECK(cycle.integrity.find("referenced twice") != std::string::npos);
}
