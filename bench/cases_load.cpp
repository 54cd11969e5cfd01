// Tree-file load cases: loading a prebuilt BVH8 tree file (mmap and into memory) at both validation levels against
// building the same tree. The target (the CLI issue's: load at least 20x faster than build) is on the default level,
// Validation::integrity (checksums and structure); the full semantic proof (Validation::full) is reported without a
// target. Needs mq::save_scene / mq::load_scene from io.hpp (MQB_HAVE_IO, detected at configure time).
#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>

#include <filesystem>
#include <set>

#include "bench_cases.hpp"
#include "bench_compare.hpp"
#include "bench_context.hpp"
#include "bench_parallel.hpp"
#include "bench_queries.hpp"
#include "bench_registry.hpp"

#if MQB_HAVE_IO
#include "meshquery/io.hpp"
#endif

#ifndef MQB_DATA_DIR
#define MQB_DATA_DIR "bench_data"
#endif

namespace mqb {

#if MQB_HAVE_IO
namespace {

/// Repetitions of every load case in full mode (the fastest is used), as many as the build cases the loads are
/// compared with get (bench/cases_build.cpp), so neither side of a load/build ratio gets more chances.
constexpr int load_repetitions = 3;

// Writes the scene's BVH8 tree file once per run into the data directory; "" when meshquery cannot build it yet.
std::string tree_file(const std::string& scene, std::string& error) {
  static std::set<std::string> written;
  const std::string path = std::string(MQB_DATA_DIR) + "/" + scene + ".bvh8.tree";
  if (written.count(path)) return path;
  const MqScene& ms = mq_scene(scene, mq::Structure::bvh, 8);
  if (!ms.scene) {
    error = ms.error;
    return "";
  }
  std::filesystem::create_directories(MQB_DATA_DIR);
  mq::save_scene(*ms.scene, path);
  written.insert(path);
  return path;
}

// Drops the tree file from the page cache, so that the case's first (untimed) load reads it in from storage as a
// loader of that mode does, and the timed loads then find the file cached the way that load left it. Without this,
// the cached file kept whatever folio sizes the kernel gave it when the bench wrote it, which depends on how
// fragmented memory was at that moment (project VM: a 57 MB tree written mid-run sat 14 of 55 MiB in 2 MiB folios,
// rewritten on a quieter machine 54 MiB, and mapping it cost 2.3 vs 0.22 ms). The file is flushed (fsync) when
// written, so every page can be dropped.
void drop_from_page_cache(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return;
  ::posix_fadvise(fd, 0, 0, POSIX_FADV_DONTNEED);
  ::close(fd);
}

// The loaded tree answers 2048 random rays exactly like the tree it was saved from.
void check_loaded(const std::string& name, const std::string& scene, const mq::Scene& loaded) {
  static std::set<std::string> seen;
  if (!seen.insert(name).second) return;
  const auto rays = random_rays(bench_mesh(scene), 2048, 5);
  std::vector<mq::Hit> a(rays.size()), b(rays.size());
  mq_scene(scene, mq::Structure::bvh, 8).scene->intersect(rays, a, {.threads = 1});
  loaded.intersect(rays, b, {.threads = 1});
  const Comparison c = compare_hits(b, a, 0.0f);
  record_check(name + " vs the built tree", c.checked, c.mismatches, c.detail);
}

// "mq.bvh8.integrity.mmap", "mq.bvh8.full.memory", ...
std::string load_impl(mq::LoadMode mode, mq::Validation validation) {
  return std::string("mq.bvh8.") + mq::to_string(validation) + (mode == mq::LoadMode::mmap ? ".mmap" : ".memory");
}

std::string add_load_case(const std::string& scene, mq::LoadMode mode, mq::Validation validation, int threads) {
  const std::string name = case_name("load", scene, load_impl(mode, validation), threads);
  const mq::LoadOptions options{.mode = mode, .validation = validation, .threads = threads};
  add_case(name, [=](benchmark::State& st) {
    std::string error;
    std::string path;
    if (!try_mq(st, [&] { path = tree_file(scene, error); })) return;
    if (path.empty()) return st.SkipWithError(("meshquery: " + error).c_str());
    std::optional<mq::Scene> loaded;
    drop_from_page_cache(path);
    if (!try_mq(st, [&] {
          loaded = mq::load_scene(path, options);
          check_loaded(name, scene, *loaded);
        }))
      return;
    for (auto _ : st) {
      st.PauseTiming();
      loaded.reset();
      st.ResumeTiming();
      loaded = mq::load_scene(path, options);
    }
    st.counters["MiB"] = static_cast<double>(std::filesystem::file_size(path)) / (1024.0 * 1024.0);
  }, load_repetitions);
  return name;
}

// The floor under a memory-mode load: only reading the file into fresh memory, as the loader's buffer gets it
// (malloc, whole 2 MiB pages asking for transparent huge pages: engine/src/io/file_bytes.cpp), with pread in
// 256 KiB pieces over the same number of threads, nothing hashed or checked. The fresh pages' faults and zeroing
// plus the copy out of the page cache are what the kernel charges any program that reads the file into memory of
// its own; the ratio rows show how close the load is to that floor and the largest load/build ratio it allows.
std::string add_read_floor_case(const std::string& scene, int threads) {
  const std::string name = case_name("load", scene, "read.fresh_memory", threads);
  add_case(name, [=](benchmark::State& st) {
    std::string error;
    std::string path;
    if (!try_mq(st, [&] { path = tree_file(scene, error); })) return;
    if (path.empty()) return st.SkipWithError(("meshquery: " + error).c_str());
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return st.SkipWithError(("cannot open " + path).c_str());
    const std::size_t size = std::filesystem::file_size(path);
    constexpr std::size_t huge = std::size_t{2} << 20, piece = std::size_t{256} << 10;
    const std::size_t used = (size + huge - 1) & ~(huge - 1), pieces = (size + piece - 1) / piece;
    bool failed = false;
    auto read_once = [&] {
      void* region = std::malloc(used + huge);
      if (region == nullptr) return failed = true, void();
      auto* data = reinterpret_cast<char*>((reinterpret_cast<std::uintptr_t>(region) + huge - 1) & ~(huge - 1));
#ifdef MADV_HUGEPAGE
      ::madvise(data, used, MADV_HUGEPAGE);
#endif
      run_chunks(pieces, threads, 1, [&](std::size_t b, std::size_t e) {
        for (std::size_t from = b * piece, to = std::min(size, e * piece); from < to;) {
          const ssize_t n = ::pread(fd, data + from, to - from, static_cast<off_t>(from));
          if (n <= 0) return failed = true, void();
          from += static_cast<std::size_t>(n);
        }
      });
      benchmark::DoNotOptimize(data);
      std::free(region);
    };
    drop_from_page_cache(path);
    read_once();  // reads the file in from storage, as the load cases' untimed first load does
    for (auto _ : st) read_once();
    ::close(fd);
    if (failed) return st.SkipWithError(("reading " + path + " failed").c_str());
    st.counters["MiB"] = static_cast<double>(size) / (1024.0 * 1024.0);
  }, load_repetitions);
  return name;
}

}  // namespace

void register_load_cases(const SceneCases& s) {
  const std::vector<int> ts = thread_counts();
  // Load and build on the same number of threads; the 20x target on the default level only.
  for (mq::Validation v : {mq::Validation::integrity, mq::Validation::full})
    for (mq::LoadMode mode : {mq::LoadMode::mmap, mq::LoadMode::memory}) {
      const std::string m = std::string(mode == mq::LoadMode::mmap ? "mmap" : "memory") + ", " +
                            (v == mq::Validation::integrity ? "integrity" : "full proof");
      for (int t : ts) {
        const std::string name = add_load_case(s.scene, mode, v, t);
        add_ratio("load (" + m + ") vs build bvh8, " + s.scene + " t" + std::to_string(t), name,
                  case_name("build", s.scene, "mq.bvh8", t), v == mq::Validation::integrity ? 20 : 0);
      }
    }
  // The floor (no target): reading the file into fresh memory, against the memory-mode load and against the build.
  for (int t : ts) {
    const std::string floor = add_read_floor_case(s.scene, t), tag = ", " + s.scene + " t" + std::to_string(t);
    add_ratio("load (memory, integrity) vs only reading the file into fresh memory" + tag,
              case_name("load", s.scene, load_impl(mq::LoadMode::memory, mq::Validation::integrity), t), floor, 0);
    add_ratio("only reading the file into fresh memory vs build bvh8" + tag, floor,
              case_name("build", s.scene, "mq.bvh8", t), 0);
  }
}

#else

void register_load_cases(const SceneCases& s) {
  const std::string name = case_name("load", s.scene, "mq.bvh8.integrity.mmap", 1);
  add_case(name, [](benchmark::State& st) {
    st.SkipWithError("meshquery: tree files (mq::load_scene in io.hpp) had not landed when this was configured");
  });
  add_ratio("load (mmap, integrity) vs build bvh8, " + s.scene + " t1", name, case_name("build", s.scene, "mq.bvh8", 1),
            20);
}

#endif

}  // namespace mqb
