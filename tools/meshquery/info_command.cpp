// meshquery info TREE|MESH: header and structure statistics of a tree file, or counts and bounds of a mesh.
#include <cstdio>
#include <memory>

#include "cli.hpp"

namespace mqcli {
namespace {

struct InfoArgs {
  std::string input;
  std::string validate = "integrity";
};

void add_bounds(JsonReport& r, const mq::Aabb& box) {
  r.add("lo_x", box.lo.x).add("lo_y", box.lo.y).add("lo_z", box.lo.z);
  r.add("hi_x", box.hi.x).add("hi_y", box.hi.y).add("hi_z", box.hi.z);
}

void info_tree(const std::string& path, mq::Validation validation) {
  const mq::TreeFileInfo h = mq::read_tree_info(path);
  const auto start = std::chrono::steady_clock::now();
  const mq::Scene scene = mq::load_scene(path, {.mode = mq::LoadMode::mmap, .validation = validation});
  const double load_seconds = seconds_since(start);
  const mq::SceneStats st = scene.stats();
  std::printf("%s: meshquery tree file, format version %u, %llu bytes\n", path.c_str(), h.version,
              static_cast<unsigned long long>(h.file_bytes));
  std::printf("  structure %s, width %d, %llu triangles, %llu vertices, triangle hash %016llx\n",
              mq::to_string(h.structure), h.width, static_cast<unsigned long long>(h.triangles),
              static_cast<unsigned long long>(h.vertices), static_cast<unsigned long long>(h.triangle_hash));
  std::printf("  built (%s) with leaf size %d, %d bins in %.3f s; %llu nodes, %llu leaves, depth %d, SAH cost %.3f\n",
              mq::to_string(h.options.quality), h.options.max_leaf_size, h.options.bins, h.build_seconds,
              static_cast<unsigned long long>(st.nodes),
              static_cast<unsigned long long>(st.leaves), st.depth, st.sah_cost);
  std::printf("  leaf sizes:");
  for (std::size_t k = 0; k < st.leaf_size_histogram.size(); ++k)
    if (st.leaf_size_histogram[k] != 0)
      std::printf(" %zu:%llu", k, static_cast<unsigned long long>(st.leaf_size_histogram[k]));
  std::printf("\n  validated (%s) and loaded (mmap) in %.6f s\n", mq::to_string(validation), load_seconds);
  JsonReport r("info");
  r.add("kind", "tree").add("file", path).add("version", static_cast<std::uint64_t>(h.version));
  r.add("count", h.triangles).add("load_seconds", load_seconds).add("threads", 1);
  r.add("validation", mq::to_string(validation));
  r.add("structure", mq::to_string(st.structure)).add("width", st.width).add("triangles", st.triangles);
  r.add("vertices", h.vertices).add("referenced_triangles", st.referenced_triangles).add("nodes", st.nodes);
  r.add("leaves", st.leaves).add("depth", st.depth).add("sah_cost", st.sah_cost).add("bytes", st.bytes);
  r.add("bytes_per_triangle", st.bytes_per_triangle).add("file_bytes", h.file_bytes);
  r.add("build_seconds", h.build_seconds).add("leaf_size", h.options.max_leaf_size).add("bins", h.options.bins);
  r.add("quality", mq::to_string(h.options.quality));
  r.add_hex("triangle_hash", h.triangle_hash);
  r.print();
}

void info_mesh(const std::string& path) {
  const auto start = std::chrono::steady_clock::now();
  const mq::Mesh mesh = load_mesh(path);
  const double load_seconds = seconds_since(start);
  const MeshSummary summary = summarize(mesh);
  const mq::Aabb& box = summary.bounds;
  const std::uint64_t non_finite = summary.non_finite, degenerate = summary.degenerate;
  std::printf("%s: mesh, %zu triangles, %zu vertices, %llu zero-area, %llu with non-finite corners\n", path.c_str(),
              mesh.triangle_count(), mesh.vertex_count(), static_cast<unsigned long long>(degenerate),
              static_cast<unsigned long long>(non_finite));
  std::printf("  bounds (%g %g %g) .. (%g %g %g), imported in %.3f s\n", box.lo.x, box.lo.y, box.lo.z, box.hi.x,
              box.hi.y, box.hi.z, load_seconds);
  JsonReport r("info");
  r.add("kind", "mesh").add("file", path).add("count", static_cast<std::uint64_t>(mesh.triangle_count()));
  r.add("load_seconds", load_seconds).add("threads", 1);
  r.add("triangles", static_cast<std::uint64_t>(mesh.triangle_count()));
  r.add("vertices", static_cast<std::uint64_t>(mesh.vertex_count()));
  r.add("degenerate_triangles", degenerate).add("non_finite_triangles", non_finite);
  add_bounds(r, box);
  r.add_hex("triangle_hash", mq::triangle_hash(mesh));
  r.print();
}

}  // namespace

void add_info_command(CLI::App& app) {
  auto args = std::make_shared<InfoArgs>();
  CLI::App* cmd = app.add_subcommand("info", "Print statistics of a tree file or a mesh file");
  cmd->add_option("FILE", args->input, "tree or mesh file")->required();
  add_validate_option(*cmd, args->validate);
  cmd->callback([args] {
    mq::is_tree_file(args->input) ? info_tree(args->input, validation_of(args->validate)) : info_mesh(args->input);
  });
}

}  // namespace mqcli
