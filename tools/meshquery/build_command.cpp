// meshquery build MESH -o TREE [--width 4|8] [--leaf-size N] [--bins B] [--structure bvh|kdtree]
//                 [--quality standard|fast] [--threads N]
#include <cstdio>
#include <memory>

#include "cli.hpp"

namespace mqcli {
namespace {

struct BuildArgs {
  std::string mesh, output, structure = "bvh", quality = "standard";
  int width = 8, leaf_size = mq::BuildOptions{}.max_leaf_size, bins = 16, threads = 0;
};

void run_build(const BuildArgs& a) {
  mq::BuildOptions options;
  options.structure = mq::parse_structure(a.structure);
  options.width = a.width;
  options.max_leaf_size = a.leaf_size;
  options.bins = a.bins;
  options.quality = mq::parse_build_quality(a.quality);
  options.threads = a.threads;
  try {
    options.validate();
  } catch (const mq::Error& e) {
    throw UsageError(e.what());
  }
  const auto import_start = std::chrono::steady_clock::now();
  mq::Mesh mesh = load_mesh(a.mesh);
  const double import_seconds = seconds_since(import_start);

  const auto build_start = std::chrono::steady_clock::now();
  const mq::Scene scene = build_with_progress(mesh, options);
  const double build_seconds = seconds_since(build_start);
  mq::save_scene(scene, a.output);

  const mq::SceneStats st = scene.stats();
  std::printf("built %s (width %d) over %zu triangles from %s in %.3f s, wrote %s\n", mq::to_string(st.structure),
              st.width, mesh.triangle_count(), a.mesh.c_str(), build_seconds, a.output.c_str());
  JsonReport("build")
      .add("count", static_cast<std::uint64_t>(mesh.triangle_count()))
      .add("build_seconds", build_seconds)
      .add("per_second", build_seconds > 0 ? static_cast<double>(mesh.triangle_count()) / build_seconds : 0.0)
      .add("threads", resolved_threads(a.threads))
      .add("import_seconds", import_seconds)
      .add("structure", mq::to_string(st.structure))
      .add("quality", mq::to_string(options.quality))
      .add("width", st.width)
      .add("nodes", st.nodes)
      .add("leaves", st.leaves)
      .add("depth", st.depth)
      .add("sah_cost", st.sah_cost)
      .add("bytes", st.bytes)
      .add("output", a.output)
      .print();
}

}  // namespace

void add_build_command(CLI::App& app) {
  auto args = std::make_shared<BuildArgs>();
  CLI::App* cmd = app.add_subcommand("build", "Build an acceleration structure over MESH and save it as a tree file");
  cmd->add_option("MESH", args->mesh, "input mesh (OFF, OBJ, PLY, STL, glTF, ...)")->required();
  cmd->add_option("-o,--output", args->output, "output tree file")->required();
  cmd->add_option("--width", args->width, "BVH node and leaf-block width")->check(CLI::IsMember({4, 8}));
  cmd->add_option("--leaf-size", args->leaf_size, "most triangles per leaf (1..64)")->check(CLI::Range(1, 64));
  cmd->add_option("--bins", args->bins, "SAH bins per axis (2..32)")->check(CLI::Range(2, 32));
  cmd->add_option("--structure", args->structure, "bvh or kdtree")->check(CLI::IsMember({"bvh", "kdtree"}));
  cmd->add_option("--quality", args->quality, "BVH build: standard (binned SAH) or fast (Morton order)")
      ->check(CLI::IsMember({"standard", "fast"}));
  add_threads_option(*cmd, args->threads);
  cmd->callback([args] { run_build(*args); });
}

}  // namespace mqcli
