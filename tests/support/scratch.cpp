#include "support/scratch.hpp"

#include <unistd.h>

#include <cstdlib>
#include <stdexcept>
#include <system_error>

namespace mq::test {

namespace {

namespace fs = std::filesystem;

// Owns the directory: made by mkdtemp (so a stale directory of an earlier process with the same pid never
// collides), removed by the destructor at exit, but only in the process that made it (a forked child that
// returns through exit() must not delete its parent's files).
class ScratchDir {
 public:
  ScratchDir() : owner_(::getpid()) {
    std::string pattern = (fs::temp_directory_path() / "mq_tests_XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("cannot create a scratch directory: " + pattern);
    path_ = pattern;
  }
  ~ScratchDir() {
    if (::getpid() != owner_) return;
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const fs::path& path() const { return path_; }

 private:
  pid_t owner_;
  fs::path path_;
};

}  // namespace

const fs::path& scratch_dir() {
  static const ScratchDir dir;
  return dir.path();
}

fs::path scratch_path(const std::string& name) { return scratch_dir() / name; }

}  // namespace mq::test
