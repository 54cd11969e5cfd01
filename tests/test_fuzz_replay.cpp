// Replays every fuzzer seed (fuzz/corpus/) and every fuzzer regression (tests/fuzz_regressions/, see its README)
// through the fuzzers' own checks, in the normal test suite: seeds keep exercising the formats they were written
// for, and a crash a fuzzer once found stays fixed.
#include <doctest/doctest.h>

#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "../fuzz/mesh_import_input.hpp"
#include "../fuzz/tree_query_check.hpp"
#include "io/import/ply_reader.hpp"
#include "io/tree_format.hpp"

using namespace mq;

namespace {

namespace fs = std::filesystem;
namespace tf = mq::detail::tree_file;

const fs::path source_root = fs::path(__FILE__).parent_path().parent_path();

std::vector<fs::path> files_in(const std::vector<fs::path>& dirs) {
  std::vector<fs::path> out;
  for (const fs::path& d : dirs)
    if (fs::is_directory(d))
      for (const auto& e : fs::directory_iterator(d))
        if (e.is_regular_file() && e.path().filename().string()[0] != '.') out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::byte> read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  const std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::byte> out(s.size());
  if (!s.empty()) std::memcpy(out.data(), s.data(), s.size());
  return out;
}

// The fuzz build skips checksum comparisons, so a tree input it found must be replayed with its checksums made
// right again (where the header and table are readable) to reach the same code here.
std::vector<std::byte> with_fixed_checksums(std::vector<std::byte> bytes) {
  tf::FileHeader h;
  if (bytes.size() < sizeof(h)) return bytes;
  std::memcpy(&h, bytes.data(), sizeof(h));
  for (std::uint32_t i = 0; i < h.section_count && i < tf::max_sections; ++i) {
    tf::SectionEntry& e = h.sections[i];
    const std::uint64_t size = bytes.size();
    if (e.element_bytes == 0 || e.offset > size || e.count > (size - e.offset) / e.element_bytes) continue;
    e.checksum = tf::checksum(bytes.data() + e.offset, e.count * e.element_bytes);
  }
  h.header_checksum = 0;
  h.header_checksum = tf::checksum(&h, sizeof(h));
  std::memcpy(bytes.data(), &h, sizeof(h));
  return bytes;
}

}  // namespace

TEST_CASE("fuzz replay: tree seeds and regressions load and answer like the naive baseline, or are rejected") {
  // Validation::full: accepted trees answer like the naive baseline. Validation::integrity: accepts at least what
  // full accepts, and every query on what it accepts runs safely (under the sanitizers: no report).
  const std::vector<fs::path> files =
      files_in({source_root / "fuzz/corpus/tree_loader", source_root / "fuzz/corpus/tree_query",
                source_root / "tests/fuzz_regressions/tree_loader", source_root / "tests/fuzz_regressions/tree_query"});
  REQUIRE(files.size() >= 6);
  int seeds_loaded = 0;
  for (const fs::path& f : files) {
    CAPTURE(f.string());
    const std::vector<std::byte> raw = read_bytes(f);
    for (const std::vector<std::byte>& bytes : {raw, with_fixed_checksums(raw)}) {
      Scene integrity;
      bool integrity_ok = true;
      try {
        integrity = load_scene_from_memory(bytes, f.string(), {.validation = Validation::integrity});
        (void)mq_fuzz::exercise_queries(integrity);
      } catch (const Error&) {
        integrity_ok = false;
      }
      Scene scene;
      try {
        scene = load_scene_from_memory(bytes, f.string(), {.validation = Validation::full});
      } catch (const Error&) {
        continue;  // rejected with a message: fine for a regression input
      }
      CHECK(integrity_ok);
      seeds_loaded += f.string().find("/fuzz/corpus/") != std::string::npos;
      CHECK(mq_fuzz::answers_like_naive(scene));
    }
  }
  CHECK(seeds_loaded >= 6);  // the seeds are valid trees (else the fuzzers would start from rejected inputs)
}

TEST_CASE("fuzz replay: mesh import seeds import, regressions import validly or are rejected") {
  const fs::path scratch = fs::temp_directory_path() / ("mq_fuzz_replay_" + std::to_string(::getpid()));
  fs::create_directories(scratch);
  const std::vector<fs::path> seeds = files_in({source_root / "fuzz/corpus/mesh_import"});
  const std::vector<fs::path> regressions = files_in({source_root / "tests/fuzz_regressions/mesh_import"});
  REQUIRE(seeds.size() >= 6);
  for (const fs::path& f : seeds) CHECK(read_bytes(f).size() > 1);
  auto import_input = [&](const fs::path& f) {
    const std::vector<std::byte> bytes = read_bytes(f);
    REQUIRE(!bytes.empty());
    const fs::path file = scratch / (std::string("input") + mq_fuzz::import_extension(std::to_integer<std::uint8_t>(bytes[0])));
    std::ofstream(file, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data() + 1),
                                                static_cast<std::streamsize>(bytes.size() - 1));
    return import_mesh(file.string());
  };
  for (const fs::path& f : seeds) {
    CAPTURE(f.string());
    // Every seed is the same quad + degenerate + triangle mesh of 4 triangles (test_io_import.cpp's), in its format.
    const Mesh mesh = import_input(f);
    CHECK(mq_fuzz::valid_import(mesh));
    CHECK(mesh.triangle_count() == 4);
  }
  for (const fs::path& f : regressions) {
    CAPTURE(f.string());
    bool valid = true;
    try {
      valid = mq_fuzz::valid_import(import_input(f));
    } catch (const Error&) {
      // rejected with a message: fine
    }
    CHECK(valid);
  }
  fs::remove_all(scratch);
}

TEST_CASE("fuzz replay: PLY reader seeds parse to the seed mesh, in every format") {
  const std::vector<fs::path> seeds = files_in({source_root / "fuzz/corpus/ply_reader"});
  REQUIRE(seeds.size() >= 5);
  for (const fs::path& f : seeds) {
    CAPTURE(f.string());
    const std::vector<std::byte> bytes = read_bytes(f);
    const Mesh mesh = detail::parse_ply({reinterpret_cast<const char*>(bytes.data()), bytes.size()}, f.string());
    CHECK(mq_fuzz::valid_import(mesh));
    CHECK(mesh.triangle_count() == 4);  // the quad (fanned), a degenerate triangle, a triangle
  }
}

// Found by the tree_query fuzzer (before the loader checked KD-tree leaf coverage, io/kdtree_validation.hpp): node 8
// of a small KD-tree file with one split value nudged (checksums made valid again) loaded, and the tree returned a
// farther hit than the closest. Now such a file must be rejected, or answer right (Validation::full).
TEST_CASE("fuzz replay: KD-tree files with a moved split plane are rejected or answer right") {
  for (const char* name : {"kd_split_moved_a.tree", "kd_split_moved_b.tree"}) {
    CAPTURE(name);
    const std::vector<std::byte> bytes = with_fixed_checksums(read_bytes(source_root / "tests/fuzz_regressions/tree_query" / name));
    bool right = true;
    try {
      right = mq_fuzz::answers_like_naive(load_scene_from_memory(bytes, name, {.validation = Validation::full}));
    } catch (const Error&) {
      // rejected
    }
    CHECK(right);
    try {  // the integrity level need not notice the moved plane, but queries on it must run safely
      (void)mq_fuzz::exercise_queries(load_scene_from_memory(bytes, name, {.validation = Validation::integrity}));
    } catch (const Error&) {
      // rejected
    }
  }
}
