#pragma once
// A scratch directory for tests that write files: one per test process, removed when the process exits.
#include <filesystem>
#include <string>

namespace mq::test {

/// This process's scratch directory (a fresh mkdtemp directory under the system temp dir, created on first
/// call; thread-safe). It is removed with everything in it when the process that created it exits normally;
/// forked children never remove it. Each process (e.g. two ctest jobs at once) gets its own directory.
const std::filesystem::path& scratch_dir();

/// scratch_dir() / name. Does not create the file.
std::filesystem::path scratch_path(const std::string& name);

}  // namespace mq::test
