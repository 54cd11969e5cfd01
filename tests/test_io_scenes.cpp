// Tree files of real builds: every structure saves and loads (mmap and memory) to bitwise-identical arrays that
// answer every ray, occlusion and closest-point query exactly as the built scene does.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "bvh/triangle_block.hpp"
#include "bvh/wide_node.hpp"
#include "../fuzz/tree_query_check.hpp"
#include "io/bvh_validation.hpp"
#include "io/file_bytes.hpp"
#include "io/tree_format.hpp"
#include "io/tree_reader.hpp"
#include "meshquery/meshquery.hpp"
#include "support/scenes.hpp"
#include "support/scratch.hpp"
#include "support/structures.hpp"

namespace {

namespace fs = std::filesystem;

// Edits element `index` of the array of T at byte `offset` of a file image: copied out into properly aligned
// storage, edited, copied back (the bytes of a std::vector<std::byte> are not 64-byte aligned, and nodes are
// alignas(64), so a Node* into them would be undefined behaviour).
template <class T, class Edit>
void edit_element(std::vector<std::byte>& b, std::size_t offset, std::size_t index, Edit edit) {
  const std::size_t at = offset + index * sizeof(T);
  REQUIRE(at + sizeof(T) <= b.size());
  T element;
  std::memcpy(&element, b.data() + at, sizeof(T));
  edit(element);
  std::memcpy(b.data() + at, &element, sizeof(T));
}

fs::path scratch(const std::string& name) { return mq::test::scratch_path(name); }

bool same_hit(const mq::Hit& a, const mq::Hit& b) { return std::memcmp(&a, &b, sizeof(a)) == 0; }
bool same_closest(const mq::ClosestPoint& a, const mq::ClosestPoint& b) { return std::memcmp(&a, &b, sizeof(a)) == 0; }

// A scene's answers to a fixed set of random rays (closest and any hit) and points, to compare scenes by.
struct Answers {
  std::vector<mq::Hit> hits;
  std::vector<std::uint8_t> occluded;
  std::vector<mq::ClosestPoint> closest;
};

Answers answers_of(const mq::Scene& scene, const mq::Aabb& box, std::size_t ray_count, std::size_t point_count) {
  const std::vector<mq::Ray> rays = mq::test::random_rays(17, ray_count, box);
  Answers a{std::vector<mq::Hit>(rays.size()), std::vector<std::uint8_t>(rays.size()), {}};
  scene.intersect(rays, a.hits);
  scene.occluded(rays, a.occluded);
  for (const mq::Vec3& p : mq::test::random_points(23, point_count, box)) a.closest.push_back(scene.closest_point(p));
  return a;
}

mq::Aabb query_box(const mq::Scene& scene) {
  const mq::Aabb box = mq::test::bounds(scene.mesh());
  return box.is_empty() ? mq::Aabb{{-1, -1, -1}, {1, 1, 1}} : box;
}

void check_same_answers(const Answers& expected, const mq::Scene& loaded, const mq::Aabb& box, const std::string& what) {
  const Answers got = answers_of(loaded, box, expected.hits.size(), expected.closest.size());
  for (std::size_t i = 0; i < expected.hits.size(); ++i) {
    CHECK_MESSAGE(same_hit(expected.hits[i], got.hits[i]), what << ": ray " << i);
    CHECK_MESSAGE(expected.occluded[i] == got.occluded[i], what << ": occlusion ray " << i);
  }
  for (std::size_t i = 0; i < expected.closest.size(); ++i)
    CHECK_MESSAGE(same_closest(expected.closest[i], got.closest[i]), what << ": closest point " << i);
}

void check_same_answers(const mq::Scene& built, const mq::Scene& loaded, const std::string& what) {
  const mq::Aabb box = query_box(built);
  check_same_answers(answers_of(built, box, 300, 100), loaded, box, what);
}

}  // namespace

TEST_CASE("io: every structure round-trips through a tree file and answers identically") {
  const std::vector<mq::test::NamedMesh> meshes = mq::test::standard_meshes();
  for (const mq::test::StructureConfig& config : mq::test::all_structures()) {
    for (std::size_t m = 0; m < meshes.size(); m += 3) {  // a third of the standard set, all structures
      const std::string what = config.name + " / " + meshes[m].name;
      const mq::Scene built = mq::Scene::build(meshes[m].mesh, config.options);
      const std::vector<std::byte> bytes = mq::serialize_scene(built);
      const fs::path path = scratch(config.name + ".tree");
      mq::save_scene(built, path.string());
      for (mq::LoadMode mode : {mq::LoadMode::mmap, mq::LoadMode::memory}) {
        const mq::Scene loaded = mq::load_scene(path.string(), mode);  // Validation::integrity
        CHECK_MESSAGE(mq::serialize_scene(mq::load_scene(path.string(), {.mode = mode, .validation = mq::Validation::full})) ==
                          bytes,
                      what << ": full validation");
        REQUIRE_MESSAGE(loaded.structure() == built.structure(), what);
        CHECK_MESSAGE(loaded.width() == built.width(), what);
        CHECK_MESSAGE(mq::serialize_scene(loaded) == bytes, what << ": not bitwise identical");
        const mq::SceneStats a = built.stats(), b = loaded.stats();
        CHECK_MESSAGE((a.nodes == b.nodes && a.leaves == b.leaves && a.depth == b.depth && a.bytes == b.bytes), what);
        check_same_answers(built, loaded, what);
      }
    }
  }
}

TEST_CASE("io: the same tree built on 1 and 2 threads gives the same file bytes") {
  // Nothing run-dependent (thread count, build time) is recorded, so a file hash can check a build's determinism.
  const mq::Mesh mesh = mq::test::random_soup(12, 20000);
  for (const mq::test::StructureConfig& config : mq::test::all_structures()) {
    mq::BuildOptions one = config.options, two = config.options;
    one.threads = 1;
    two.threads = 2;
    const mq::Scene a = mq::Scene::build(mesh, one), b = mq::Scene::build(mesh, two);
    CHECK_MESSAGE(mq::serialize_scene(a) == mq::serialize_scene(b), config.name);
  }
}

TEST_CASE("io: built trees truncated at every byte offset are rejected (bvh8, kdtree; both levels)") {
  const mq::Mesh mesh = mq::test::sphere(4, 6);
  for (mq::Structure s : {mq::Structure::bvh, mq::Structure::kdtree}) {
    const std::vector<std::byte> full = mq::serialize_scene(mq::Scene::build(mesh, mq::BuildOptions{.structure = s}));
    REQUIRE(full.size() < 16384);
    for (std::size_t n = 0; n < full.size(); ++n)
      for (mq::Validation v : {mq::Validation::integrity, mq::Validation::full})
        CHECK_THROWS_AS((void)mq::load_scene_from_memory(std::span(full.data(), n), "cut", {.validation = v}), mq::Error);
  }
}

TEST_CASE("io: a KD-tree file with a root box that misses a triangle is rejected") {
  namespace tf = mq::detail::tree_file;
  std::vector<std::byte> b =
      mq::serialize_scene(mq::Scene::build(mq::test::random_soup(4, 100), mq::BuildOptions{.structure = mq::Structure::kdtree}));
  tf::FileHeader h;
  std::memcpy(&h, b.data(), sizeof(h));
  REQUIRE(h.sections[4].kind == static_cast<std::uint32_t>(tf::SectionKind::kd_bounds));
  auto* box = reinterpret_cast<mq::Aabb*>(b.data() + h.sections[4].offset);
  box->hi.x -= 0.5f;
  h.sections[4].checksum = tf::checksum(box, sizeof(mq::Aabb));
  h.header_checksum = 0;
  h.header_checksum = tf::checksum(&h, sizeof(h));
  std::memcpy(b.data(), &h, sizeof(h));
  CHECK_THROWS_WITH_AS((void)mq::load_scene_from_memory(b, "kd.tree", {.validation = mq::Validation::full}),
                       doctest::Contains("root box"), mq::Error);
  // The integrity level does not replay the partition: it loads, and every query runs safely.
  (void)mq_fuzz::exercise_queries(mq::load_scene_from_memory(b, "kd.tree", {.validation = mq::Validation::integrity}));
}

TEST_CASE("io: small trees load identically by mmap and into memory (huge-page and plain buffers)") {
  // Below, at and above AlignedBuffer::huge_threshold (256 KiB): plain and huge-page memory buffers.
  for (std::size_t tris : {std::size_t{300}, std::size_t{2500}, std::size_t{6000}}) {
    const std::vector<std::byte> bytes =
        mq::serialize_scene(mq::Scene::build(mq::test::random_soup(13, tris), mq::BuildOptions{.width = 8}));
    const fs::path path = scratch("small.tree");
    mq::save_scene(mq::load_scene_from_memory(bytes), path.string());
    for (mq::LoadMode mode : {mq::LoadMode::mmap, mq::LoadMode::memory})
      for (int threads : {1, 2}) CHECK(mq::serialize_scene(mq::load_scene(path.string(), mode, threads)) == bytes);
  }
}

TEST_CASE("io: a multi-megabyte tree loads identically by mmap and into memory, on 1 and 2 threads") {
  // Large enough (> 2 MiB) for the huge-page buffer of LoadMode::memory.
  const mq::Scene built = mq::Scene::build(mq::test::random_soup(8, 40000), mq::BuildOptions{.width = 8});
  const std::vector<std::byte> bytes = mq::serialize_scene(built);
  REQUIRE(bytes.size() > (std::size_t{3} << 20));
  const fs::path path = scratch("large.tree");
  mq::save_scene(built, path.string());
  for (mq::LoadMode mode : {mq::LoadMode::mmap, mq::LoadMode::memory})
    for (int threads : {1, 2}) {
      const mq::Scene loaded = mq::load_scene(path.string(), mode, threads);
      CHECK(mq::serialize_scene(loaded) == bytes);
    }
  CHECK(mq::serialize_scene(mq::load_scene_from_memory(bytes, "large", 2)) == bytes);
}

TEST_CASE("io: a KD-tree file whose leaf misses a triangle overlapping its cell is rejected") {
  namespace tf = mq::detail::tree_file;
  const mq::Scene built =
      mq::Scene::build(mq::test::random_soup(5, 400, 1.0f, {}, 0.3f), mq::BuildOptions{.structure = mq::Structure::kdtree});
  std::vector<std::byte> b = mq::serialize_scene(built);
  REQUIRE(mq::load_scene_from_memory(b).structure() == mq::Structure::kdtree);
  tf::FileHeader h;
  std::memcpy(&h, b.data(), sizeof(h));
  REQUIRE(h.sections[3].kind == static_cast<std::uint32_t>(tf::SectionKind::kd_prims));
  auto* prims = reinterpret_cast<std::uint32_t*>(b.data() + h.sections[3].offset);
  const std::size_t n = h.sections[3].count;
  // A triangle listed by two leaves (it crosses a split): drop it from its first leaf by repeating a neighbour
  // there, so it is still in some leaf and every id stays valid; only the coverage check can notice.
  std::size_t victim = n;
  for (std::size_t i = 1; i < n && victim == n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      if (prims[j] == prims[i] && prims[i - 1] != prims[i]) {
        victim = i;
        break;
      }
  REQUIRE(victim < n);
  const std::uint32_t dropped = prims[victim];
  prims[victim] = prims[victim - 1];
  h.sections[3].checksum = tf::checksum(prims, n * sizeof(std::uint32_t));
  h.header_checksum = 0;
  h.header_checksum = tf::checksum(&h, sizeof(h));
  std::memcpy(b.data(), &h, sizeof(h));
  std::string error;
  (void)mq_fuzz::exercise_queries(mq::load_scene_from_memory(b, "kd.tree", {.validation = mq::Validation::integrity}));
  try {
    (void)mq::load_scene_from_memory(b, "kd.tree", {.validation = mq::Validation::full});
  } catch (const mq::Error& e) {
    error = e.what();
  }
  CHECK_MESSAGE(error.find("does not list triangle " + std::to_string(dropped)) != std::string::npos, error);
}

TEST_CASE("io: damage anywhere in a large BVH file is found on every load path (streamed checks)") {
  // Large enough that one-thread loads read, hash and check the blocks in many pieces: damage in the first, a
  // middle and the last piece, with every checksum re-fixed (only the structural checks can notice), and bit flips
  // (only the checksums can), through the file in both modes and from memory, on 1 and 2 threads.
  namespace tf = mq::detail::tree_file;
  using Block = mq::detail::TriangleBlock<8>;
  using Node = mq::detail::WideNode<8>;
  const mq::Scene built = mq::Scene::build(mq::test::random_soup(12, 30000), mq::BuildOptions{.width = 8});
  const std::vector<std::byte> full = mq::serialize_scene(built);
  tf::FileHeader h;
  std::memcpy(&h, full.data(), sizeof(h));
  REQUIRE(h.sections[3].kind == static_cast<std::uint32_t>(tf::SectionKind::bvh_blocks));
  const std::size_t block_count = h.sections[3].count, node_count = h.sections[2].count;
  REQUIRE(block_count > 2000);
  REQUIRE(full.size() > (std::size_t{2} << 20));  // read in several pieces on 2 threads (FileBytes::fetch_all)
  const auto reseal = [](std::vector<std::byte>& b) {
    tf::FileHeader hh;
    std::memcpy(&hh, b.data(), sizeof(hh));
    for (std::uint32_t i = 0; i < hh.section_count; ++i)
      hh.sections[i].checksum = tf::checksum(b.data() + hh.sections[i].offset, hh.sections[i].count * hh.sections[i].element_bytes);
    hh.header_checksum = 0;
    hh.header_checksum = tf::checksum(&hh, sizeof(hh));
    std::memcpy(b.data(), &hh, sizeof(hh));
  };
  const auto errors = [&](const std::vector<std::byte>& b, mq::Validation v) {
    std::vector<std::string> seen;
    const fs::path path = scratch("damaged_large.tree");
    std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
    for (int threads : {1, 2}) {
      for (mq::LoadMode mode : {mq::LoadMode::mmap, mq::LoadMode::memory}) {
        try {
          (void)mq::load_scene(path.string(), {.mode = mode, .validation = v, .threads = threads});
          seen.push_back("");
        } catch (const mq::Error& e) {
          const std::string what = e.what();
          seen.push_back(what.substr(what.find(": ") + 2));  // without the name, which differs
        }
      }
      try {
        (void)mq::load_scene_from_memory(b, path.string(), {.validation = v, .threads = threads});
        seen.push_back("");
      } catch (const mq::Error& e) {
        const std::string what = e.what();
        seen.push_back(what.substr(what.find(": ") + 2));
      }
    }
    return seen;
  };
  // Full: every path gives `part`. Integrity (the two-thread loads also with the work split, which this file is too
  // small for by default): every path gives `part` when `integrity_rejects`, otherwise every path loads.
  const auto expect = [&](const std::vector<std::byte>& b, const std::string& part, const std::string& what,
                          bool integrity_rejects) {
    std::vector<std::string> seen = errors(b, mq::Validation::full);  // the block check on SIMD gathers
    mq::detail::block_loads_override = 2;                             // and on its plain-loads path
    for (std::string& e : errors(b, mq::Validation::full)) seen.push_back(std::move(e));
    mq::detail::block_loads_override = 0;
    for (const std::string& e : seen) {
      CHECK_MESSAGE(e == seen[0], what << ": '" << e << "' vs '" << seen[0] << "'");
      CHECK_MESSAGE(e.find(part) != std::string::npos, what << ": expected '" << part << "', got '" << e << "'");
    }
    std::vector<std::string> integrity = errors(b, mq::Validation::integrity);
    mq::detail::integrity_split_override = 2;
    for (std::string& e : errors(b, mq::Validation::integrity)) integrity.push_back(std::move(e));
    mq::detail::integrity_split_override = 0;
    for (const std::string& e : integrity) {
      if (integrity_rejects) {
        CHECK_MESSAGE(e == seen[0], what << " (integrity): '" << e << "' vs '" << seen[0] << "'");
      } else {
        CHECK_MESSAGE(e.empty(), what << " (integrity): '" << e << "'");
      }
    }
  };
  for (const std::size_t target : {std::size_t{3}, block_count / 2, block_count - 1}) {
    std::vector<std::byte> b = full;
    edit_element<Block>(b, h.sections[3].offset, target, [](Block& k) { k.v1_y[0] = std::nextafter(k.v1_y[0], 1e30f); });
    reseal(b);
    expect(b, "block " + std::to_string(target) + " lane 0: corners of prim", "moved corner in block " + std::to_string(target),
           false);
    b = full;
    edit_element<Block>(b, h.sections[3].offset, target, [](Block& k) { k.prim[0] = 0xFFFFFFF0u; });
    reseal(b);
    expect(b, "block " + std::to_string(target) + " lane 0: prim id", "bad prim id in block " + std::to_string(target),
           true);
    b = full;
    b[h.sections[3].offset + target * sizeof(Block) + 7] ^= std::byte{0x10};
    expect(b, "checksum mismatch", "flipped bit in block " + std::to_string(target), true);
  }
  {  // the last node: a lane box shrunk below its triangles
    std::vector<std::byte> b = full;
    edit_element<Node>(b, h.sections[2].offset, node_count - 1, [](Node& last) { last.hi_x[0] = last.lo_x[0] - 1.0f; });
    reseal(b);
    expect(b, "node " + std::to_string(node_count - 1) + " lane 0", "shrunk box in the last node", true);  // lo > hi
  }
  {  // the last vertex moved, so its triangles' stored corners no longer match
    std::vector<std::byte> b = full;
    edit_element<mq::Vec3>(b, h.sections[0].offset, h.sections[0].count - 1, [](mq::Vec3& v) { v.z += 0.25f; });
    reseal(b);
    expect(b, "differ from the mesh", "moved last vertex", false);
  }
  std::vector<std::byte> tail = full;  // the very last byte of the file
  tail.back() ^= std::byte{1};
  expect(tail, "checksum mismatch", "flipped last byte", true);
}

TEST_CASE("io: a tree loaded into memory does not depend on its file (truncated, rewritten, deleted after load)") {
  // LoadMode::memory owns its bytes; LoadMode::mmap is documented to need the file unchanged, so it is not tested
  // here. Sizes below and above AlignedBuffer::huge_threshold and a multi-megabyte file; every structure that the
  // format stores; both validation levels and 1 and 2 threads.
  for (std::size_t tris : {std::size_t{300}, std::size_t{40000}}) {
    for (const mq::test::StructureConfig& config : mq::test::all_structures()) {
      const mq::Mesh mesh = mq::test::random_soup(31, tris);
      mq::BuildOptions options = config.options;
      const mq::Scene built = mq::Scene::build(mesh, options);
      const std::vector<std::byte> bytes = mq::serialize_scene(built);
      // The bytes comparisons prove the loaded scene identical; the answers show it still works without its file.
      // The built scene's answers once, and fewer queries at 40K triangles, where the naive baselines cost O(N).
      const mq::Aabb box = query_box(built);
      const Answers expected = answers_of(built, box, tris > 1000 ? 64 : 300, tris > 1000 ? 16 : 100);
      for (mq::Validation v : {mq::Validation::integrity, mq::Validation::full})
        for (int threads : {1, 2}) {
          const std::string what = config.name + " / " + std::to_string(tris) + " tris / " + mq::to_string(v) +
                                   " / t" + std::to_string(threads);
          const fs::path path = scratch("owned.tree");
          mq::save_scene(built, path.string());
          std::optional<mq::Scene> loaded = mq::load_scene(path.string(), {.mode = mq::LoadMode::memory,
                                                                           .validation = v, .threads = threads});
          // Truncate to nothing, grow back with garbage in place (same inode), then delete.
          fs::resize_file(path, 0);
          {
            std::vector<char> garbage(bytes.size(), static_cast<char>(0x5A));
            std::ofstream out(path, std::ios::binary | std::ios::in);
            out.write(garbage.data(), static_cast<std::streamsize>(garbage.size()));
          }
          CHECK_MESSAGE(mq::serialize_scene(*loaded) == bytes, what << ": after rewriting");
          check_same_answers(expected, *loaded, box, what + ": after rewriting");
          fs::remove(path);
          CHECK_MESSAGE(mq::serialize_scene(*loaded) == bytes, what << ": after deleting");
          check_same_answers(expected, *loaded, box, what + ": after deleting");
        }
    }
  }
}

TEST_CASE("io: loads into memory read no byte before fetching it (new buffers poisoned, memory reused)") {
  // Memory buffers come from the allocator uninitialised (memory an earlier load freed is handed out again):
  // poisoning every new buffer with 0xA5 must change nothing, for good files (identical bytes) and damaged ones
  // (still rejected), and a damaged file loaded right after its good twin of the same size (whose freed buffer the
  // allocator may hand out again, holding the good bytes) must be rejected too. Sizes below and above
  // AlignedBuffer::huge_threshold; every structure; both levels; 1 and 2 threads, split or not.
  struct Poison {
    explicit Poison(bool on) { mq::detail::poison_new_buffers = on; }
    ~Poison() { mq::detail::poison_new_buffers = false; }
  };
  struct Split {
    explicit Split(int s) { mq::detail::integrity_split_override = s; }
    ~Split() { mq::detail::integrity_split_override = 0; }
  };
  for (std::size_t tris : {std::size_t{300}, std::size_t{40000}})
    for (const mq::test::StructureConfig& config : mq::test::all_structures()) {
      const std::vector<std::byte> bytes =
          mq::serialize_scene(mq::Scene::build(mq::test::random_soup(37, tris), config.options));
      const fs::path path = scratch("poisoned.tree"), bad_path = scratch("poisoned_bad.tree");
      mq::save_scene(mq::load_scene_from_memory(bytes), path.string());
      for (bool poison : {true, false})
        for (mq::Validation v : {mq::Validation::integrity, mq::Validation::full})
          for (int threads : {1, 2})
            for (int split : {1, 2}) {
              if (threads == 1 && split == 2) continue;
              const Poison p(poison);
              const Split s(split);
              const std::string what = config.name + " / " + std::to_string(tris) + " / " + mq::to_string(v) +
                                       " / t" + std::to_string(threads) + (split == 2 ? " split" : "") +
                                       (poison ? " / poisoned" : "");
              const mq::LoadOptions o{.mode = mq::LoadMode::memory, .validation = v, .threads = threads};
              CHECK_MESSAGE(mq::serialize_scene(mq::load_scene(path.string(), o)) == bytes, what);
              CHECK_MESSAGE(mq::serialize_scene(mq::load_scene_from_memory(bytes, "poisoned", o)) == bytes, what);
              // Damage near the start, in the middle and at the end, each right after a good load.
              for (std::size_t at : {std::size_t{400}, bytes.size() / 2, bytes.size() - 1}) {
                std::vector<std::byte> bad = bytes;
                bad[at] ^= std::byte{0x10};
                (void)mq::load_scene_from_memory(bytes, "good", o);
                CHECK_THROWS_AS_MESSAGE((void)mq::load_scene_from_memory(bad, "poisoned", o), mq::Error,
                                        what << " @" << at);
                {
                  std::ofstream out(bad_path, std::ios::binary | std::ios::trunc);
                  out.write(reinterpret_cast<const char*>(bad.data()), static_cast<std::streamsize>(bad.size()));
                }
                (void)mq::load_scene(path.string(), o);
                CHECK_THROWS_AS_MESSAGE((void)mq::load_scene(bad_path.string(), o), mq::Error, what << " @" << at);
              }
              CHECK_THROWS_AS_MESSAGE(
                  (void)mq::load_scene_from_memory(std::span(bytes.data(), bytes.size() - 64), "poisoned", o),
                  mq::Error, what);
            }
    }
}
