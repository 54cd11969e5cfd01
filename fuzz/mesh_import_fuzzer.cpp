// libFuzzer target: mesh import along the CLI's path (meshquery::import's import_mesh: our OFF and PLY readers,
// Assimp for OBJ, STL, glTF and GLB). The first input byte picks the format (the file extension, byte % 6), the rest
// is the file. import_mesh reads a path, as the CLI does, so the bytes go to a scratch file first (in /dev/shm when it
// exists). Any input must either give a valid Mesh (every index in range, ids in file order) or throw mq::Error.
// Seed files in corpus/mesh_import/ start with their selector byte (mesh_import_input.hpp).
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

#include "meshquery/meshquery.hpp"
#include "mesh_import_input.hpp"

namespace {

std::string scratch_path(const char* extension) {
  static const std::string dir = [] {
    std::error_code ec;
    if (std::filesystem::is_directory("/dev/shm", ec)) return std::string("/dev/shm");
    return std::filesystem::temp_directory_path().string();
  }();
  return dir + "/mq_import_fuzz_" + std::to_string(::getpid()) + extension;
}

bool write_file(const std::string& path, const std::uint8_t* data, std::size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return false;
  const bool ok = std::fwrite(data, 1, size, f) == size;
  return std::fclose(f) == 0 && ok;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::string path = scratch_path(mq_fuzz::import_extension(data[0]));
  if (!write_file(path, data + 1, size - 1)) __builtin_trap();  // the scratch directory must be writable
  try {
    const mq::Mesh mesh = mq::import_mesh(path);
    if (!mq_fuzz::valid_import(mesh)) __builtin_trap();
    // A built scene over whatever was imported answers a query without a sanitizer report.
    const mq::Scene scene = mq::Scene::build(mesh, {.threads = 1});
    (void)scene.closest_point({0.5f, 0.5f, 0.5f});
  } catch (const mq::Error&) {
    // rejected with a message: the expected outcome for most inputs
  }
  std::remove(path.c_str());
  return 0;
}
