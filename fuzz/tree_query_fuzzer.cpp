// libFuzzer target: queries on a loaded fuzzed tree, at both validation levels. Loaded with Validation::full, it must
// answer exactly like the naive baseline built from the file's own mesh (tree_query_check.hpp); loaded with
// Validation::integrity (which must accept whatever full accepts), every query must run safely, answers unchecked.
// Any disagreement traps, so libFuzzer reports it as a crash. The fuzz build skips checksums, so mutated nodes,
// blocks and bounds reach the structural validation. Seeds: corpus/tree_query/ (small saved trees of every
// structure).
#include <cstddef>
#include <cstdint>
#include <span>

#include "tree_query_check.hpp"

namespace {

bool load(std::span<const std::byte> bytes, mq::Validation validation, mq::Scene& scene) {
  try {
    scene = mq::load_scene_from_memory(bytes, "fuzz.tree", {.validation = validation});
    return true;
  } catch (const mq::Error&) {
    return false;  // rejected: the expected outcome for almost every input
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::span<const std::byte> bytes = std::as_bytes(std::span(data, size));
  mq::Scene full, integrity;
  const bool full_ok = load(bytes, mq::Validation::full, full);
  const bool integrity_ok = load(bytes, mq::Validation::integrity, integrity);
  if (full_ok && !integrity_ok) __builtin_trap();  // integrity checks a subset of what full checks
  if (full_ok && !mq_fuzz::answers_like_naive(full)) __builtin_trap();
  if (integrity_ok) {
    volatile std::uint64_t sink = mq_fuzz::exercise_queries(integrity);
    (void)sink;
  }
  return 0;
}
