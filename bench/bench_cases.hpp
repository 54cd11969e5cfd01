#pragma once
// Case registration, one function per query kind (cases_*.cpp). Cases are registered scene by scene so the
// per-scene caches (bench_context) are built once and freed before the next scene.
#include <string>
#include <vector>

namespace mqb {

/// What to register for one scene. `big` drops the slowest variants (KD-tree, Embree high quality, CGAL).
struct SceneCases {
  std::string scene;
  bool big = false;
};

/// Thread counts every multi-threaded case runs with: 1 and all (just 1 on a 1-core machine).
std::vector<int> thread_counts();
/// "<kind>/<scene>/<impl>/t<threads>".
std::string case_name(const std::string& kind, const std::string& scene, const std::string& impl, int threads);

void register_build_cases(const SceneCases& s);
void register_trace_cases(const SceneCases& s);
void register_closest_cases(const SceneCases& s);
void register_collide_cases(const SceneCases& s);
void register_load_cases(const SceneCases& s);
void register_hostile_cases(const SceneCases& s);  // NaN/inf rays against normal rays (cases_hostile.cpp)
/// The machine's own N-threads-vs-1 ceilings (cases_machine.cpp), once per run; their case names, for run_rounds.
void register_machine_cases();
std::vector<std::string> machine_case_names();

}  // namespace mqb
