// meshquery_bench: every case of the bench (build, trace, closest point, mesh-mesh, tree-file load), meshquery
// and the reference libraries side by side in one run, then a summary of meshquery/reference speedups and of the
// validations that ran before timing.
//
//   meshquery_bench [--quick] [--mq_scenes=A,B,...] [--mq_min_time=S] [--mq_summary=FILE.md] [--mq_tsv=FILE.tsv]
//                   [--mq_max_mismatch=F] [--mq_rounds=N] [benchmark flags, e.g. --benchmark_filter=REGEX]
//
// Scenes: sphere20k, armadillo, overlap, armadillo_s2 (832K), armadillo_s4 (13.3M), or any CGAL sample mesh
// name with an optional _s<k> subdivision suffix; collide cases run on armadillo (and armadillo_s1 in full mode).
// --quick (or MQ_BENCH_QUICK=1): small scenes, 2 iterations per case: the CI smoke test, well under a minute.
// --mq_rounds=N (full mode): after the main pass, N more runs of every case that a ratio row with a target
// compares (cases under 2 s per iteration), alternating in order; each case's time is its fastest run (run_rounds).
// --benchmark_out=FILE is written by the bench itself (JSON only: --benchmark_out_format=json or none), so that it
// holds the runs of every pass.
// Exits 1 when a validation found more than F (default 0.01) of its sample disagreeing.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>

#include <sys/mman.h>
#include <unistd.h>

#include "bench_cases.hpp"
#include "build_peak_probe.hpp"
#include "bench_mesh.hpp"
#include "bench_registry.hpp"

#if MQB_HAVE_EMBREE
#include "ref_embree.hpp"
#endif

namespace mqb {

std::vector<int> thread_counts() {
  if (config().max_threads > 1) return {1, config().max_threads};
  return {1};
}

std::string case_name(const std::string& kind, const std::string& scene, const std::string& impl, int threads) {
  return kind + "/" + scene + "/" + impl + "/t" + std::to_string(threads);
}

namespace {

void register_all(const std::string& scene_list) {
  std::vector<SceneCases> scenes;
  std::vector<std::string> collide_scenes;
  if (!scene_list.empty()) {
    std::stringstream ss(scene_list);
    for (std::string sc; std::getline(ss, sc, ',');) scenes.push_back({sc, sc.find("_s4") != std::string::npos});
    collide_scenes = {"armadillo"};
  } else if (config().quick) {
    scenes = {{"sphere20k"}, {"armadillo"}};
    collide_scenes = {"armadillo"};
  } else {
    scenes = {{"sphere20k"}, {"armadillo"}, {"overlap"}, {"armadillo_s2"}, {"armadillo_s4", true}};
    collide_scenes = {"armadillo", "armadillo_s1"};
  }
  for (const SceneCases& s : scenes) {
    if (!bench_mesh_available(s.scene)) {
      std::fprintf(stderr, "notice: scene %s unavailable: its cases are skipped\n", s.scene.c_str());
      continue;
    }
    register_build_cases(s);
    register_load_cases(s);
    register_trace_cases(s);
    register_closest_cases(s);
    register_hostile_cases(s);
  }
  for (const std::string& sc : collide_scenes) {
    if (!bench_mesh_available(sc)) {
      std::fprintf(stderr, "notice: scene %s unavailable: collide cases skipped\n", sc.c_str());
      continue;
    }
    register_collide_cases({sc});
  }
  register_machine_cases();
}

/// Touches `bytes` of fresh anonymous memory once (huge pages where offered) and returns it. On the project's VM
/// the first touch of guest memory that the host has not backed yet costs ~10x a later touch (measured: 0.6 GB/s
/// the first time, 6.5 GB/s once backed), so without this the first big build of a run -- whichever library's it
/// is -- pays a cost the later ones do not. Returns the seconds it took.
double warm_guest_memory(std::size_t bytes) {
  const auto start = std::chrono::steady_clock::now();
  void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (p == MAP_FAILED) return 0.0;
#if defined(MADV_HUGEPAGE)
  madvise(p, bytes, MADV_HUGEPAGE);
#endif
  auto* c = static_cast<volatile char*>(p);
  for (std::size_t i = 0; i < bytes; i += 4096) c[i] = 1;
  munmap(p, bytes);
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void reference_notices() {
#if MQB_HAVE_EMBREE
  benchmark::AddCustomContext("embree", EmbreeRef::describe());
#else
  std::fprintf(stderr, "notice: Embree 3 not found at configure time (libembree-dev): Embree cases skipped\n");
#endif
#if MQB_HAVE_CGAL
  benchmark::AddCustomContext("cgal", "CGAL AABB_tree, Epick kernel, -O2");
#else
  std::fprintf(stderr, "notice: CGAL not found at configure time (libcgal-dev): CGAL cases skipped\n");
#endif
#if MQB_HAVE_FCL
  benchmark::AddCustomContext("fcl", "FCL " MQB_FCL_VERSION " BVHModel<OBBRSS> double, all contacts");
#else
  std::fprintf(stderr, "notice: FCL not found at configure time (libfcl-dev): FCL cases skipped\n");
#endif
}

}  // namespace
}  // namespace mqb

int main(int argc, char** argv) {
  using namespace mqb;
  std::string summary_path, tsv_path, scene_list, json_path;
  double max_mismatch = 0.01;
  int rounds = 0;
  if (const char* q = std::getenv("MQ_BENCH_QUICK"); q && std::strcmp(q, "0") != 0 && *q) config().quick = true;
  // Our flags first; the rest goes to Google Benchmark.
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--mq_build_peak=", 0) == 0)  // internal: the memory target's fresh probe process
      return run_build_peak_probe(a.substr(16));
    if (a == "--quick")
      config().quick = true;
    else if (a.rfind("--mq_scenes=", 0) == 0)
      scene_list = a.substr(12);
    else if (a.rfind("--mq_min_time=", 0) == 0)
      config().min_time = std::stod(a.substr(14));
    else if (a.rfind("--mq_summary=", 0) == 0)
      summary_path = a.substr(13);
    else if (a.rfind("--mq_tsv=", 0) == 0)
      tsv_path = a.substr(9);
    else if (a.rfind("--mq_max_mismatch=", 0) == 0)
      max_mismatch = std::stod(a.substr(18));
    else if (a.rfind("--mq_rounds=", 0) == 0)
      rounds = std::stoi(a.substr(12));
    else if (a.rfind("--benchmark_out=", 0) == 0)
      json_path = a.substr(16);
    else if (a.rfind("--benchmark_out_format=", 0) == 0) {
      if (a != "--benchmark_out_format=json") {
        std::fprintf(stderr, "meshquery_bench: --benchmark_out is written as JSON only (got %s)\n", a.c_str());
        return 2;
      }
    } else
      argv[kept++] = argv[i];
  }
  argc = kept;
  config().max_threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 2;
  benchmark::AddCustomContext("mode", config().quick ? "quick" : "full");
  reference_notices();
  register_all(scene_list);
  // The 13M scene's builds allocate over a GiB each: back that memory once, before any case is timed.
  if ((!config().quick && scene_list.empty()) || scene_list.find("_s4") != std::string::npos) {
    const std::size_t warm = std::size_t{4} << 30;
    const double seconds = warm_guest_memory(warm);
    char line[160];
    std::snprintf(line, sizeof line, "4 GiB of fresh memory touched once before the cases, in %.2f s", seconds);
    benchmark::AddCustomContext("memory warm-up", line);
  }

  RatioReporter reporter(isatty(fileno(stdout)) ? benchmark::ConsoleReporter::OO_ColorTabular
                                                 : benchmark::ConsoleReporter::OO_Tabular);
  std::ofstream json;
  if (!json_path.empty()) {
    json.open(json_path);
    if (!json) {
      std::fprintf(stderr, "meshquery_bench: cannot write %s\n", json_path.c_str());
      return 1;
    }
    reporter.tee_json(json);
  }
  benchmark::RunSpecifiedBenchmarks(&reporter);
  if (rounds > 0 && !config().quick) {
    // The target rows' cases, and the machine's ceilings that the "threads vs 1" rows are read against.
    std::vector<std::string> names = reporter.target_cases(2.0);
    for (const std::string& n : machine_case_names())
      if (reporter.ran(n)) names.push_back(n);
    run_rounds(reporter, names, rounds);
  }
  reporter.finish_json();
  std::ostringstream summary;
  reporter.write_summary(summary);
  std::cout << "\n## meshquery / reference (speedup = reference time / meshquery time, same work)\n\n"
            << summary.str() << std::flush;
  if (!summary_path.empty()) std::ofstream(summary_path) << summary.str();
  if (!tsv_path.empty()) {
    std::ofstream tsv(tsv_path);
    reporter.write_tsv(tsv);
  }
  benchmark::Shutdown();
  const double worst = worst_mismatch_fraction();
  if (worst > max_mismatch) {
    std::fprintf(stderr, "meshquery_bench: a validation disagreed on %.2f%% of its sample (limit %.2f%%)\n",
                 100 * worst, 100 * max_mismatch);
    return 1;
  }
  return 0;
}
