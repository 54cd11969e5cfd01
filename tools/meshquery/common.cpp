// Shared CLI helpers: opening scenes, build progress, record files, the JSON report.
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include "cli.hpp"

namespace mqcli {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

int resolved_threads(int threads) {
  if (threads > 0) return threads;
  return std::max(1u, std::thread::hardware_concurrency());
}

double millions_per_second(std::uint64_t count, double seconds) {
  return seconds > 0 ? static_cast<double>(count) / seconds * 1e-6 : 0.0;
}

mq::Mesh load_mesh(const std::string& path) { return mq::import_mesh(path); }

mq::BuildOptions scene_build_options(const std::string& structure, int threads) {
  mq::BuildOptions build;
  build.structure = structure.empty() ? mq::Structure::bvh : mq::parse_structure(structure);
  build.threads = threads;
  return build;
}

void add_threads_option(CLI::App& cmd, int& threads) {
  cmd.add_option("--threads", threads, "worker threads, 0 = all")->check(CLI::NonNegativeNumber);
}

void add_validate_option(CLI::App& cmd, std::string& validate) {
  cmd.add_option("--validate", validate,
                 "how a tree file is checked on load: integrity (default: checksums and structure, safe for any "
                 "input) or full (also proves the tree answers like a fresh build; slower)")
      ->check(CLI::IsMember({"integrity", "full"}));
}

mq::Validation validation_of(const std::string& validate) {
  return validate == "full" ? mq::Validation::full : mq::Validation::integrity;
}

void add_kernel_option(CLI::App& cmd, std::string& kernel) {
  cmd.add_option("--kernel", kernel, "ray kernel")->check(CLI::IsMember({"auto", "single", "packet8", "packet16"}));
}

void add_structure_option(CLI::App& cmd, std::string& structure, const char* help) {
  cmd.add_option("--structure", structure, help)->check(CLI::IsMember({"bvh", "kdtree", "naive", "bbox"}));
}

MeshSummary summarize(const mq::Mesh& mesh) {
  MeshSummary s;
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    if (!mesh.is_finite_triangle(t)) {
      ++s.non_finite;
      continue;
    }
    const mq::Triangle tri = mesh.triangle(t);
    if (mq::length(mq::cross(tri.v1 - tri.v0, tri.v2 - tri.v0)) == 0.0f) ++s.degenerate;
    s.bounds.grow(tri.v0);
    s.bounds.grow(tri.v1);
    s.bounds.grow(tri.v2);
  }
  return s;
}

mq::Scene build_with_progress(mq::Mesh mesh, const mq::BuildOptions& options) {
  if (!::isatty(STDERR_FILENO)) return mq::Scene::build(std::move(mesh), options);
  // Elapsed-time indicator: the engine has no progress callback, so show that work is going on and for how long.
  std::mutex m;
  std::condition_variable cv;
  bool done = false;
  const auto start = std::chrono::steady_clock::now();
  std::thread ticker([&] {
    std::unique_lock lock(m);
    while (!cv.wait_for(lock, std::chrono::milliseconds(500), [&] { return done; }))
      std::fprintf(stderr, "\rmeshquery: building %s over %zu triangles... %.1f s", mq::to_string(options.structure),
                   mesh.triangle_count(), seconds_since(start));
  });
  auto finish = [&] {
    {
      std::lock_guard lock(m);
      done = true;
    }
    cv.notify_all();
    ticker.join();
    if (seconds_since(start) >= 0.5) std::fprintf(stderr, "\rmeshquery: build done in %.2f s%30s\n", seconds_since(start), "");
  };
  try {
    mq::Scene s = mq::Scene::build(mesh, options);
    finish();
    return s;
  } catch (...) {
    finish();
    throw;
  }
}

OpenedScene open_scene(const std::string& path, const mq::BuildOptions& options,
                       const std::string& structure_requested, mq::Validation validation) {
  OpenedScene out;
  const auto start = std::chrono::steady_clock::now();
  if (mq::is_tree_file(path)) {
    out.scene = mq::load_scene(path, {.mode = mq::LoadMode::mmap, .validation = validation});
    out.loaded = true;
    out.validation = validation;
    out.seconds = seconds_since(start);
    if (!structure_requested.empty() && structure_requested != mq::to_string(out.scene.structure()))
      throw UsageError("--structure " + structure_requested + " given, but " + path + " is a prebuilt " +
                       mq::to_string(out.scene.structure()) + " tree (--structure applies to mesh files)");
    return out;
  }
  mq::Mesh mesh = load_mesh(path);
  const auto build_start = std::chrono::steady_clock::now();
  out.scene = build_with_progress(std::move(mesh), options);
  out.seconds = seconds_since(build_start);
  return out;
}

std::vector<std::byte> read_record_bytes(const std::string& path, std::size_t record_bytes, const char* what) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw mq::Error(path + ": no such file");
  if (!std::filesystem::is_regular_file(path, ec)) throw mq::Error(path + ": not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw mq::Error(path + ": cannot open");
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) throw mq::Error(path + ": cannot read the size: " + ec.message());
  if (size == 0) throw mq::Error(path + ": empty " + what + " file");
  if (size % record_bytes != 0)
    throw mq::Error(path + ": " + std::to_string(size) + " bytes is not a multiple of the " +
                    std::to_string(record_bytes) + "-byte " + what + " record (" + std::to_string(size % record_bytes) +
                    " trailing bytes at offset " + std::to_string(size - size % record_bytes) + ")");
  std::vector<std::byte> bytes(size);
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size));
  if (static_cast<std::uintmax_t>(in.gcount()) != size) throw mq::Error(path + ": short read");
  return bytes;
}

namespace {

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", c);
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

}  // namespace

JsonReport& JsonReport::add(const std::string& key, const std::string& value) {
  body_ += (body_.empty() ? "" : ",") + quoted(key) + ":" + quoted(value);
  return *this;
}

JsonReport& JsonReport::add(const std::string& key, double value) {
  char buf[64];
  if (std::isfinite(value))
    std::snprintf(buf, sizeof(buf), "%.9g", value);
  else
    std::snprintf(buf, sizeof(buf), "null");
  body_ += (body_.empty() ? "" : ",") + quoted(key) + ":" + buf;
  return *this;
}

JsonReport& JsonReport::add(const std::string& key, std::uint64_t value) {
  body_ += (body_.empty() ? "" : ",") + quoted(key) + ":" + std::to_string(value);
  return *this;
}

JsonReport& JsonReport::add_rate(std::uint64_t count, double seconds) {
  add("count", count);
  add("seconds", seconds);
  return add("per_second", seconds > 0 ? static_cast<double>(count) / seconds : std::nan(""));
}

JsonReport& JsonReport::add_run(std::uint64_t count, double seconds, int threads) {
  add_rate(count, seconds);
  return add("threads", resolved_threads(threads));
}

JsonReport& JsonReport::add_hex(const std::string& key, std::uint64_t value) {
  char hex[32];
  std::snprintf(hex, sizeof(hex), "%016llx", static_cast<unsigned long long>(value));
  return add(key, hex);
}

void JsonReport::print() const {
  std::printf("{%s}\n", body_.c_str());
  std::fflush(stdout);
}

}  // namespace mqcli
