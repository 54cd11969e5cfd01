// Tree-file load cases: loading a prebuilt tree against building the same tree (the CLI issue's target: load
// at least 20x faster than build). Needs mq::save_scene / mq::load_scene from io.hpp (MQB_HAVE_IO).
#include "bench_cases.hpp"
#include "bench_context.hpp"
#include "bench_registry.hpp"

namespace mqb {

void register_load_cases(const SceneCases& s) {
  const std::string name = case_name("load", s.scene, "mq.bvh8", 1);
  add_case(name, [](benchmark::State& st) {
    st.SkipWithError("meshquery: tree files (mq::load_scene in io.hpp) have not landed yet");
  });
  add_ratio("load vs build bvh8, " + s.scene + " t1", name, case_name("build", s.scene, "mq.bvh8", 1), 20);
}

}  // namespace mqb
