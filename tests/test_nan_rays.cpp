// "NaN and inf rays miss, at about a normal ray's cost" (RELIABILITY.md), the part a test can check without timing:
// a NaN/inf ray is rejected before it touches the tree. The scene is loaded by mmap from a tree file, so its nodes,
// triangle blocks and mesh all live in that one mapping; a child process makes the mapping unreadable and runs the
// hostile rays. A ray that read a single node, block or vertex would fault (the child exits 77 from its SIGSEGV
// handler); a positive control shows that a normal ray does fault. bench/cases_hostile.cpp measures the cost.
#include <doctest/doctest.h>

#ifdef __linux__
#include <signal.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "support/scenes.hpp"
#include "support/structures.hpp"

using namespace mq;

namespace {

constexpr int fault_exit = 77;
const float qnan = std::numeric_limits<float>::quiet_NaN();

// The [begin, end) addresses of the mappings of `path` (from /proc/self/maps); {0, 0} when not mapped.
std::pair<std::uintptr_t, std::uintptr_t> mapping_of(const std::filesystem::path& path) {
  const std::string wanted = std::filesystem::canonical(path).string();
  std::ifstream maps("/proc/self/maps");
  std::uintptr_t lo = 0, hi = 0;
  for (std::string line; std::getline(maps, line);) {
    if (line.size() < wanted.size() || line.compare(line.size() - wanted.size(), wanted.size(), wanted) != 0) continue;
    std::istringstream in(line);
    std::uintptr_t b = 0, e = 0;
    char dash = 0;
    in >> std::hex >> b >> dash >> e;
    if (lo == 0 || b < lo) lo = b;
    if (e > hi) hi = e;
  }
  return {lo, hi};
}

// Runs fn() in a forked child with [lo, hi) unreadable; returns its exit code (fault_exit when it touched it).
int run_without_access(std::uintptr_t lo, std::uintptr_t hi, const std::function<int()>& fn) {
  const pid_t pid = ::fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    struct sigaction sa = {};
    sa.sa_handler = [](int) { ::_exit(fault_exit); };
    ::sigaction(SIGSEGV, &sa, nullptr);
    ::sigaction(SIGBUS, &sa, nullptr);
    if (::mprotect(reinterpret_cast<void*>(lo), hi - lo, PROT_NONE) != 0) ::_exit(2);
    ::_exit(fn());
  }
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::vector<Ray> hostile_rays() {
  return {
      {{qnan, 0, 0}, {1, 0, 0}},         {{0, 0, 0}, {qnan, 0, 0}},         {{inf, 0, 0}, {-1, 0, 0}},
      {{0, -inf, 0}, {0, 1, 0}},         {{0, 0, 0}, {inf, 1, 0}},          {{0, 0, 0}, {0, 0, -inf}},
      {{0, 0, 0}, {1, 0, 0}, qnan},      {{0, 0, 0}, {1, 0, 0}, 0.0f, qnan}, {{qnan, qnan, qnan}, {qnan, qnan, qnan}},
      {{0, 0, 0}, {0, 0, 0}},            {{0, 0, 0}, {1, 0, 0}, 2.0f, 1.0f},
  };
  // Not listed: an infinite t-range such as [inf, inf] or [-inf, -inf] with a finite origin and direction. The
  // Ray contract does not call it invalid; the BVHs and the naive scan do read the tree for it (measured by this
  // test) and miss, the BVH at the root box. test_hostile_inputs.cpp checks that it misses.
}

}  // namespace

TEST_CASE("nan rays: NaN and inf rays miss without reading the tree (every structure, single and batch kernels)") {
  const Mesh mesh = test::sphere(12, 24);
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("mq_nan_rays_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  // 16 hostile rays per kind so a whole packet of 8 or 16 is hostile, plus the mixed list.
  std::vector<Ray> batch;
  for (int i = 0; i < 16; ++i) batch.push_back({{qnan, 0, 0}, {1, 0, 0}});
  const std::vector<Ray> mixed = hostile_rays();
  for (const auto& config : test::all_structures()) {
    CAPTURE(config.name);
    const std::filesystem::path file = dir / (config.name + ".tree");
    try {
      save_scene(Scene::build(mesh, config.options), file.string());
    } catch (const Error& e) {
      MESSAGE("not saveable, skipped: " << e.what());  // a structure the tree format does not store
      continue;
    }
    const Scene scene = load_scene(file.string(), LoadMode::mmap);
    REQUIRE(scene.structure() == config.options.structure);
    const auto [lo, hi] = mapping_of(file);
    REQUIRE(lo != 0);
    REQUIRE(hi > lo);
    // Batch calls set up the executor in the parent, so the child only runs queries.
    std::vector<Hit> hits(batch.size());
    std::vector<std::uint8_t> occluded(batch.size());
    scene.intersect(batch, hits, {.threads = 1});

    // Positive control: a normal ray reads the tree, so it faults.
    CHECK(run_without_access(lo, hi, [&] { return scene.intersect(Ray{{0, 0, 0}, {1, 0, 0}}).is_hit() ? 0 : 1; }) ==
          fault_exit);
    for (std::size_t i = 0; i < mixed.size(); ++i) {
      CAPTURE(i);
      CHECK(run_without_access(lo, hi, [&] { return scene.intersect(mixed[i]).is_hit() ? 1 : 0; }) == 0);
      CHECK(run_without_access(lo, hi, [&] { return scene.occluded(mixed[i]) ? 1 : 0; }) == 0);
    }
    for (Kernel k : {Kernel::single, Kernel::packet8, Kernel::packet16}) {
      CAPTURE(to_string(k));
      CHECK(run_without_access(lo, hi, [&] {
              scene.intersect(batch, hits, {k, 1});
              scene.occluded(batch, occluded, {k, 1});
              for (std::size_t i = 0; i < batch.size(); ++i)
                if (hits[i].is_hit() || occluded[i]) return 1;
              return 0;
            }) == 0);
    }
  }
  std::filesystem::remove_all(dir);
}

#endif  // __linux__
