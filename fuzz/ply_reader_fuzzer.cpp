// libFuzzer target: our PLY reader on the CLI's import path (ascii and both binary byte orders). Any input either
// parses into a valid Mesh (at least one triangle, every index in range) or throws mq::Error, and returns: the
// per-input -timeout of the CTest run turns a loop into a report.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "io/import/ply_reader.hpp"
#include "mesh_import_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const mq::Mesh mesh = mq::detail::parse_ply(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.ply");
    if (!mq_fuzz::valid_import(mesh)) __builtin_trap();
  } catch (const mq::Error&) {
  }
  return 0;
}
