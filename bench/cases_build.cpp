// Build cases: meshquery's BVH4/BVH8/KD-tree against Embree 3's medium (default, binned SAH) and high quality
// builders, on 1 thread and on all threads. Counters: Mtris/s and bytes per triangle.
#include <cstdio>
#include <set>

#include "bench_cases.hpp"
#include "bench_compare.hpp"
#include "bench_context.hpp"
#include "bench_memory.hpp"
#include "bench_queries.hpp"
#include "bench_registry.hpp"
#include "build_peak_probe.hpp"

namespace mqb {
namespace {

/// Every build case (meshquery's and the references') runs this many times; the tables take the fastest. A
/// build is one short call whose time follows the host's speed of the moment (this VM's speed changes from run
/// to run by up to ~1.4x), and the 13M-triangle cases run a single iteration.
constexpr int build_repetitions = 3;

// Mtris/s, bytes per triangle of the structure, and the peak resident memory the build added (MiB) over the
// mesh and everything else already loaded.
void tris_counter(benchmark::State& st, std::size_t tris, double bytes, const PeakMemory& peak) {
  st.counters["Mtris/s"] = benchmark::Counter(static_cast<double>(tris) / 1e6, benchmark::Counter::kIsIterationInvariantRate);
  st.counters["B/tri"] = bytes / static_cast<double>(tris);
  st.counters["peakMiB"] = static_cast<double>(peak.rise()) / (1024.0 * 1024.0);
}

// The freshly built tree answers 2048 random rays like Embree (or, without Embree, like itself: nothing to check).
bool first_time(const std::string& name) {
  static std::set<std::string> seen;
  return seen.insert(name).second;
}

// False on the first call for `name`, true after (the memory target is recorded once per case).
bool memory_already_recorded(const std::string& name) {
  static std::set<std::string> seen;
  return !seen.insert(name).second;
}

void check_build(const std::string& name, const std::string& scene, const mq::Scene& built) {
#if MQB_HAVE_EMBREE
  const auto rays = random_rays(bench_mesh(scene), 2048, 99);
  std::vector<mq::Hit> mine(rays.size()), ref(rays.size());
  built.intersect(rays, mine, {.threads = 1});
  embree_scene(scene, EmbreeQuality::medium, false).intersect1(rays, ref, 1, false);
  const Comparison c = compare_hits(mine, ref, 1e-5f * mq::length(bench_mesh(scene).bounds().extent()));
  record_check(name + " (2048 random rays) vs embree", c.checked, c.mismatches, c.detail);
#else
  (void)scene, (void)built;
  record_check(name, 0, 0, "no reference available");
#endif
}

// The memory target for the big (13M-triangle) scene: building it takes at most 4 GiB of peak resident
// memory, and tree plus leaf triangles take at most 80 bytes per triangle. The peak is measured in a fresh process
// that holds only the mesh and builds the tree (build_peak_probe.hpp), as a user's program would; the in-bench rise
// is printed beside it. Recorded as a check, so the summary lists it and a miss fails the run like a wrong answer.
void check_memory_target(const std::string& name, const std::string& scene, int width, int threads, std::size_t tris,
                         double bytes, const PeakMemory& peak) {
  constexpr double max_peak_gib = 4.0, max_bytes_per_tri = 80.0;
  const double gib = double(1u << 30);
  const BuildPeak probe = measure_build_peak(scene, width, threads);
  if (!probe.ok) return record_check(name + " memory target", 2, 2, "fresh-process probe failed: " + probe.error);
  const double peak_gib = static_cast<double>(probe.peak_bytes) / gib;
  const double per_tri = bytes / static_cast<double>(tris);
  char detail[320];
  std::snprintf(detail, sizeof detail,
                "fresh process: peak %.2f GiB with the mesh (%.2f GiB before the build; target <= %.0f); %.1f B/tri "
                "(target <= %.0f); in this process the build added %.2f GiB",
                peak_gib, static_cast<double>(probe.mesh_bytes) / gib, max_peak_gib, per_tri, max_bytes_per_tri,
                static_cast<double>(peak.rise()) / gib);
  const std::size_t misses = std::size_t(peak_gib > max_peak_gib) + std::size_t(per_tri > max_bytes_per_tri) +
                             std::size_t(probe.tree_bytes != static_cast<std::uint64_t>(bytes));
  record_check(name + " memory target", 3, misses, detail);
}

std::string add_mq_build(const std::string& scene, mq::Structure structure, int width, int threads, bool big,
                         mq::BuildQuality quality = mq::BuildQuality::standard) {
  const std::string fast = quality == mq::BuildQuality::fast ? ".fast" : "";
  const std::string name = case_name("build", scene, "mq." + structure_label(structure, width) + fast, threads);
  add_case(name, [=](benchmark::State& st) {
    const mq::Mesh& mesh = mq_mesh(scene);
    const mq::BuildOptions opt{.structure = structure, .width = width, .threads = threads, .quality = quality};
    std::optional<mq::Scene> built;
    if (first_time(name)) {  // once per case, not on every call the framework makes while sizing iterations
      if (!try_mq(st, [&] { built = mq::Scene::build(mesh, opt); })) return;
      try {
        check_build(name, scene, *built);
      } catch (const std::exception& e) {
        record_check(name, 0, 0, std::string("trace failed: ") + e.what());
      }
      built.reset();
    }
    const PeakMemory peak;
    for (auto _ : st) {
      st.PauseTiming();
      built.reset();  // freeing the previous tree is not part of a build
      st.ResumeTiming();
      built = mq::Scene::build(mesh, opt);
    }
    tris_counter(st, mesh.triangle_count(), static_cast<double>(built->stats().bytes), peak);
    if (big && structure == mq::Structure::bvh && !memory_already_recorded(name))
      check_memory_target(name, scene, width, threads, mesh.triangle_count(),
                          static_cast<double>(built->stats().bytes), peak);
  }, build_repetitions);
  return name;
}

#if MQB_HAVE_EMBREE
std::string add_embree_build(const std::string& scene, EmbreeQuality quality, int threads) {
  const std::string name = case_name(
      "build", scene,
      quality == EmbreeQuality::high ? "embree.high" : quality == EmbreeQuality::low ? "embree.low" : "embree.medium",
      threads);
  add_case(name, [=](benchmark::State& st) {
    const BenchMesh& mesh = bench_mesh(scene);
    prepare_embree_buffers(mesh);
    std::unique_ptr<EmbreeRef> built;
    const PeakMemory peak;
    for (auto _ : st) {
      st.PauseTiming();
      built.reset();
      st.ResumeTiming();
      built = std::make_unique<EmbreeRef>(mesh, quality, false, threads);
    }
    tris_counter(st, mesh.triangle_count(), static_cast<double>(built->bytes()), peak);
  }, build_repetitions);
  return name;
}
#endif

}  // namespace

void register_build_cases(const SceneCases& s) {
  using mq::Structure;
  const std::vector<int> ts = thread_counts();
  for (int t : ts) {
    const std::string tag = ", " + s.scene + " t" + std::to_string(t);
    const std::string b4 = add_mq_build(s.scene, Structure::bvh, 4, t, s.big);
    const std::string b8 = add_mq_build(s.scene, Structure::bvh, 8, t, s.big);
    std::string kd;
    if (!s.big) kd = add_mq_build(s.scene, Structure::kdtree, 1, t, false);
#if MQB_HAVE_EMBREE
    const std::string em = add_embree_build(s.scene, EmbreeQuality::medium, t);
    add_ratio("build bvh4 vs embree medium" + tag, b4, em, 1.5);
    add_ratio("build bvh8 vs embree medium" + tag, b8, em, 1.5);
    if (!kd.empty()) add_ratio("build kdtree vs embree medium" + tag, kd, em, 0);
    if (!s.big) {
      const std::string eh = add_embree_build(s.scene, EmbreeQuality::high, t);
      add_ratio("build bvh8 vs embree high" + tag, b8, eh, 0);
      // Fast builds (Morton order) against Embree's low quality (its Morton builder); no target.
      const std::string f8 = add_mq_build(s.scene, Structure::bvh, 8, t, false, mq::BuildQuality::fast);
      const std::string el = add_embree_build(s.scene, EmbreeQuality::low, t);
      add_ratio("build bvh8 fast vs embree low" + tag, f8, el, 0);
    }
#endif
  }
  if (ts.size() > 1) {
    const std::string N = std::to_string(ts.back());
    add_ratio("build bvh8 " + N + " threads vs 1, " + s.scene, case_name("build", s.scene, "mq.bvh8", ts.back()),
              case_name("build", s.scene, "mq.bvh8", 1), 0);
  }
}

}  // namespace mqb
