// libFuzzer target: queries on a loaded fuzzed tree. Whatever the loader accepts must answer exactly like the
// naive baseline built from the file's own mesh (tree_query_check.hpp); any disagreement traps, so libFuzzer reports
// it as a crash. The fuzz build skips checksums, so mutated nodes, blocks and bounds reach the structural
// validation. Seeds: corpus/tree_query/ (small saved trees of every structure).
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
  if (!mq_fuzz::answers_like_naive(scene)) __builtin_trap();
  return 0;
}
