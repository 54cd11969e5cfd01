// libFuzzer target: the OFF mesh reader on the CLI's import path. Any input either parses into a valid Mesh (every
// index in range) or throws mq::Error.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "io/import/off_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const mq::Mesh mesh = mq::detail::parse_off(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.off");
    for (std::uint32_t i : mesh.indices())
      if (i >= mesh.vertex_count()) __builtin_trap();
  } catch (const mq::Error&) {
  }
  return 0;
}
