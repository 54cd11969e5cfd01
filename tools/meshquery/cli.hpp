#pragma once
// Shared pieces of the meshquery CLI: errors and exit codes, opening a SCENE (mesh or tree file), binary record
// files, the JSON report line. Only the public engine API is used.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include <meshquery/meshquery.hpp>

namespace mqcli {

/// A usage error found after parsing (e.g. a malformed --size): exit code 2, like CLI11's own parse errors.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A scene and how it was obtained: built from a mesh (build_seconds) or loaded from a tree file (load_seconds).
struct OpenedScene {
  mq::Scene scene;
  bool loaded = false;   ///< true: a tree file was loaded
  double seconds = 0.0;  ///< build or load time
  mq::Validation validation = mq::Validation::integrity;  ///< how a loaded tree was validated
};

/// SCENE argument: a tree file (recognised by its magic) is loaded by mmap, validated at `validation`; anything else
/// is imported as a mesh and built with `options`. When a tree is loaded, `structure_requested` (if set) must match
/// its structure.
OpenedScene open_scene(const std::string& path, const mq::BuildOptions& options,
                       const std::string& structure_requested = "",
                       mq::Validation validation = mq::Validation::integrity);

/// Imports a mesh file; errors name the file.
mq::Mesh load_mesh(const std::string& path);

/// How a SCENE given as a mesh file is built: `structure` as given to --structure (empty: bvh), `threads` (--threads).
mq::BuildOptions scene_build_options(const std::string& structure, int threads);

/// The options several commands share, registered the same way everywhere.
void add_threads_option(CLI::App& cmd, int& threads);
void add_kernel_option(CLI::App& cmd, std::string& kernel);
/// --validate integrity|full: how a tree file given as SCENE is validated on load (default integrity).
void add_validate_option(CLI::App& cmd, std::string& validate);
/// The mq::Validation a --validate value names ("integrity" or "full", checked by add_validate_option).
mq::Validation validation_of(const std::string& validate);
void add_structure_option(CLI::App& cmd, std::string& structure,
                          const char* help = "structure to build when SCENE is a mesh (default bvh)");

/// Bounds of a mesh's finite triangles (empty when there is none), and counts of its non-finite and zero-area
/// triangles.
struct MeshSummary {
  mq::Aabb bounds;
  std::uint64_t non_finite = 0, degenerate = 0;
};
MeshSummary summarize(const mq::Mesh& mesh);

/// Builds with an elapsed-time indicator on stderr when stderr is a terminal.
mq::Scene build_with_progress(mq::Mesh mesh, const mq::BuildOptions& options);

/// Reads a headerless little-endian file of fixed-size records; errors for missing, empty or misaligned files.
std::vector<std::byte> read_record_bytes(const std::string& path, std::size_t record_bytes, const char* what);

template <class T>
std::vector<T> read_records(const std::string& path, const char* what) {
  const std::vector<std::byte> bytes = read_record_bytes(path, sizeof(T), what);
  std::vector<T> out(bytes.size() / sizeof(T));
  if (!bytes.empty()) std::memcpy(out.data(), bytes.data(), bytes.size());
  return out;
}

/// Writes records atomically (temporary file + rename).
template <class T>
void write_records(const std::string& path, std::span<const T> records) {
  mq::write_file_atomically(path, std::as_bytes(records));
}

/// Threads actually used for a --threads value (0 = all hardware threads).
int resolved_threads(int threads);

/// Seconds since `start`.
double seconds_since(std::chrono::steady_clock::time_point start);

/// Millions of `count` per second, 0 when no time was measured (the human-readable summary lines).
double millions_per_second(std::uint64_t count, double seconds);

/// One JSON object, printed as the last line of stdout by every command.
class JsonReport {
 public:
  explicit JsonReport(const std::string& command) { add("command", command); }
  JsonReport& add(const std::string& key, const std::string& value);
  JsonReport& add(const std::string& key, const char* value) { return add(key, std::string(value)); }
  JsonReport& add(const std::string& key, double value);
  JsonReport& add(const std::string& key, std::uint64_t value);
  JsonReport& add(const std::string& key, int value) { return add(key, static_cast<std::uint64_t>(value)); }
  /// count, seconds, per_second = count / seconds (null when seconds is 0).
  JsonReport& add_rate(std::uint64_t count, double seconds);
  /// add_rate, then threads: the threads a --threads value resolves to.
  JsonReport& add_run(std::uint64_t count, double seconds, int threads);
  /// A 64-bit value as 16 hex digits (a string).
  JsonReport& add_hex(const std::string& key, std::uint64_t value);
  /// build_seconds or load_seconds.
  /// build_seconds or load_seconds (and validation: the level a loaded tree was validated at).
  JsonReport& add_origin(const OpenedScene& s) {
    if (s.loaded) add("validation", mq::to_string(s.validation));
    return add(s.loaded ? "load_seconds" : "build_seconds", s.seconds);
  }
  void print() const;

 private:
  std::string body_;
};

// One registration function per command (each in its own file).
void add_build_command(CLI::App& app);
void add_info_command(CLI::App& app);
void add_trace_command(CLI::App& app);
void add_closest_command(CLI::App& app);
void add_collide_command(CLI::App& app);
void add_render_command(CLI::App& app);

}  // namespace mqcli
