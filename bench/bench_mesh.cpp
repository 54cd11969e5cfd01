#include "bench_mesh.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#ifndef MQB_DATA_DIR
#define MQB_DATA_DIR "bench_data"
#endif

namespace mqb {
namespace fs = std::filesystem;

mq::Aabb BenchMesh::bounds() const {
  mq::Aabb b;
  for (const mq::Vec3& p : positions) b.grow(p);
  return b;
}

BenchMesh read_off(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("read_off: cannot open " + path);
  // Tokens without '#' comments; the OFF header may share its line with the counts.
  std::vector<std::string> tokens;
  std::string line;
  while (std::getline(in, line)) {
    if (auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream ls(line);
    std::string t;
    while (ls >> t) tokens.push_back(std::move(t));
  }
  std::size_t at = 0;
  auto next = [&](const char* what) -> const std::string& {
    if (at >= tokens.size()) throw std::runtime_error("read_off: " + path + ": file ends before " + what);
    return tokens[at++];
  };
  if (next("header") != "OFF") throw std::runtime_error("read_off: " + path + ": not an ASCII OFF file");
  const unsigned long nv = std::stoul(next("vertex count"));
  const unsigned long nf = std::stoul(next("face count"));
  next("edge count");
  BenchMesh m;
  m.name = fs::path(path).stem().string();
  m.positions.resize(nv);
  for (auto& p : m.positions) {
    p.x = std::stof(next("vertex"));
    p.y = std::stof(next("vertex"));
    p.z = std::stof(next("vertex"));
  }
  m.indices.reserve(3 * nf);
  for (unsigned long f = 0; f < nf; ++f) {
    const unsigned long k = std::stoul(next("face"));
    std::vector<std::uint32_t> poly(k);
    for (auto& i : poly) {
      i = static_cast<std::uint32_t>(std::stoul(next("face index")));
      if (i >= nv) throw std::runtime_error("read_off: " + path + ": face " + std::to_string(f) + " index out of range");
    }
    for (unsigned long j = 1; j + 1 < k; ++j) m.indices.insert(m.indices.end(), {poly[0], poly[j], poly[j + 1]});
  }
  return m;
}

BenchMesh subdivide_midpoint(const BenchMesh& mesh) {
  BenchMesh out;
  out.name = mesh.name;
  out.positions = mesh.positions;
  out.indices.reserve(mesh.indices.size() * 4);
  std::unordered_map<std::uint64_t, std::uint32_t> midpoint;
  midpoint.reserve(mesh.indices.size());
  auto mid = [&](std::uint32_t a, std::uint32_t b) {
    const std::uint64_t key = (std::uint64_t{std::min(a, b)} << 32) | std::max(a, b);
    auto [it, inserted] = midpoint.try_emplace(key, static_cast<std::uint32_t>(out.positions.size()));
    if (inserted) out.positions.push_back((mesh.positions[a] + mesh.positions[b]) * 0.5f);
    return it->second;
  };
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    const std::uint32_t a = mesh.indices[3 * t], b = mesh.indices[3 * t + 1], c = mesh.indices[3 * t + 2];
    const std::uint32_t ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
    out.indices.insert(out.indices.end(), {a, ab, ca, ab, b, bc, ca, bc, c, ab, bc, ca});
  }
  return out;
}

BenchMesh make_icosphere(int levels, float bumpiness) {
  const float g = (1.0f + std::sqrt(5.0f)) / 2.0f;
  BenchMesh m;
  m.name = "icosphere";
  m.positions = {{-1, g, 0}, {1, g, 0}, {-1, -g, 0}, {1, -g, 0}, {0, -1, g}, {0, 1, g},
                 {0, -1, -g}, {0, 1, -g}, {g, 0, -1}, {g, 0, 1}, {-g, 0, -1}, {-g, 0, 1}};
  m.indices = {0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4, 11, 10, 2, 10, 7, 6, 7, 1, 8,
               3, 9, 4, 3, 4, 2, 3, 2, 6, 3, 6, 8, 3, 8, 9, 4, 9, 5, 2, 4, 11, 6, 2, 10, 8, 6, 7, 9, 8, 1};
  for (int l = 0; l < levels; ++l) m = subdivide_midpoint(m);
  std::uint32_t state = 12345u;
  for (mq::Vec3& p : m.positions) {
    state = state * 1664525u + 1013904223u;
    const float bump = 1.0f + bumpiness * (static_cast<float>(state >> 8) / 16777216.0f - 0.5f);
    p = p * (bump / mq::length(p));
  }
  return m;
}

BenchMesh normalized(const BenchMesh& mesh, mq::Vec3 center, float size) {
  const mq::Aabb b = mesh.bounds();
  const mq::Vec3 e = b.extent();
  const float s = size / std::max({e.x, e.y, e.z, 1e-30f});
  const mq::Vec3 c = (b.lo + b.hi) * 0.5f;
  BenchMesh out = mesh;
  for (mq::Vec3& p : out.positions) p = center + (p - c) * s;
  return out;
}

BenchMesh concatenate(const std::vector<BenchMesh>& parts, const std::string& name) {
  BenchMesh out;
  out.name = name;
  for (const BenchMesh& p : parts) {
    const auto base = static_cast<std::uint32_t>(out.positions.size());
    out.positions.insert(out.positions.end(), p.positions.begin(), p.positions.end());
    for (std::uint32_t i : p.indices) out.indices.push_back(base + i);
  }
  return out;
}

BenchMesh transformed(const BenchMesh& mesh, const mq::Transform& t, const std::string& name) {
  BenchMesh out = mesh;
  out.name = name;
  for (mq::Vec3& p : out.positions) p = t.apply_point(p);
  return out;
}

namespace {

const char* const kCgalMeshes[] = {"armadillo", "bunny00", "camel", "cow", "bull", "elephant"};

std::string data_dir() {
  if (const char* env = std::getenv("MQ_BENCH_DATA")) return env;
  return MQB_DATA_DIR;
}

std::string cgal_archive() {
  for (const char* p : {"/usr/share/doc/libcgal-dev/data.tar.gz", "/usr/share/doc/libcgal-demo/data.tar.gz"})
    if (fs::exists(p)) return p;
  return "";
}

// Extracts the sample meshes once per process (and once per build dir: extracted files are kept).
bool ensure_extracted() {
  static int state = -1;  // -1 unknown, 0 unavailable, 1 ready
  if (state >= 0) return state == 1;
  const std::string dir = data_dir();
  bool all = true;
  for (const char* n : kCgalMeshes) all = all && fs::exists(dir + "/" + n + ".off");
  if (all) return (state = 1) == 1;
  const std::string archive = cgal_archive();
  if (archive.empty()) {
    std::fprintf(stderr, "notice: CGAL sample meshes unavailable (install libcgal-demo): real-mesh cases skipped\n");
    return (state = 0) == 1;
  }
  fs::create_directories(dir);
  std::string cmd = "tar -xzf '" + archive + "' -C '" + dir + "' --strip-components=2";
  for (const char* n : kCgalMeshes) cmd += std::string(" data/meshes/") + n + ".off";
  std::fprintf(stderr, "extracting CGAL sample meshes into %s\n", dir.c_str());
  if (std::system(cmd.c_str()) != 0) {
    std::fprintf(stderr, "notice: extracting %s failed: real-mesh cases skipped\n", archive.c_str());
    return (state = 0) == 1;
  }
  return (state = 1) == 1;
}

bool is_cgal_mesh(const std::string& base) {
  return std::find(std::begin(kCgalMeshes), std::end(kCgalMeshes), base) != std::end(kCgalMeshes);
}

// "armadillo_s2" -> {"armadillo", 2}; "armadillo" -> {"armadillo", 0}.
std::pair<std::string, int> split_levels(const std::string& name) {
  const auto pos = name.rfind("_s");
  if (pos != std::string::npos && pos + 2 < name.size() &&
      std::all_of(name.begin() + static_cast<long>(pos) + 2, name.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return {name.substr(0, pos), std::stoi(name.substr(pos + 2))};
  return {name, 0};
}

BenchMesh make_overlap_scene() {
  // Six meshes of similar size, centres 0.45 apart on a ring: neighbours overlap.
  std::vector<BenchMesh> parts;
  int i = 0;
  for (const char* n : kCgalMeshes) {
    const float a = 2.0f * 3.14159265f * static_cast<float>(i++) / 6.0f;
    parts.push_back(normalized(bench_mesh(n), {0.45f * std::cos(a), 0.45f * std::sin(a), 0.1f * std::sin(3 * a)}, 1.0f));
  }
  return concatenate(parts, "overlap");
}

}  // namespace

std::string cgal_mesh_path(const std::string& name) {
  if (!ensure_extracted()) return "";
  return data_dir() + "/" + name + ".off";
}

bool bench_mesh_available(const std::string& name) {
  const auto [base, levels] = split_levels(name);
  if (base == "sphere20k") return true;
  if (base == "overlap" || is_cgal_mesh(base)) return ensure_extracted();
  return false;
}

const BenchMesh& bench_mesh(const std::string& name) {
  static std::map<std::string, std::unique_ptr<BenchMesh>> cache;
  if (auto it = cache.find(name); it != cache.end()) return *it->second;
  const auto [base, levels] = split_levels(name);
  BenchMesh m;
  if (levels > 0) {
    m = subdivide_midpoint(bench_mesh(levels == 1 ? base : base + "_s" + std::to_string(levels - 1)));
  } else if (base == "sphere20k") {
    m = make_icosphere(5, 0.02f);
  } else if (base == "overlap") {
    if (!ensure_extracted()) throw std::runtime_error("scene 'overlap' needs the CGAL sample meshes");
    m = make_overlap_scene();
  } else if (is_cgal_mesh(base)) {
    const std::string path = cgal_mesh_path(base);
    if (path.empty()) throw std::runtime_error("mesh '" + base + "' unavailable (install libcgal-demo)");
    m = read_off(path);
  } else {
    throw std::runtime_error("unknown bench scene '" + name + "'");
  }
  m.name = name;
  return *cache.emplace(name, std::make_unique<BenchMesh>(std::move(m))).first->second;
}

}  // namespace mqb
