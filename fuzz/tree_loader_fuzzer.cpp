// libFuzzer target: the tree-file loader at its default level (Validation::integrity), then every query kind on
// whatever it accepts. Any input must either load (and then answer every query without a sanitizer report; the
// answers of a crafted tree may be wrong) or throw mq::Error. The fuzz build skips checksums, so mutated inputs are
// exactly the crafted files (checksums recomputed) that the integrity level must survive.
#include <cstddef>
#include <cstdint>
#include <span>

#include "tree_query_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  mq::Scene scene;
  try {
    scene = mq::load_scene_from_memory(std::as_bytes(std::span(data, size)), "fuzz.tree");
  } catch (const mq::Error&) {
    return 0;  // rejected: the expected outcome for almost every input
  }
  volatile std::uint64_t sink = mq_fuzz::exercise_queries(scene);
  (void)sink;
  return 0;
}
