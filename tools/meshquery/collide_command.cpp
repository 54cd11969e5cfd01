// meshquery collide A B -o PAIRS [--transform-b m00 m01 ... m33] [--threads N]
// PAIRS: 8-byte records (uint32 prim_a, prim_b), sorted by (a, b).
#include <cmath>
#include <cstdio>
#include <memory>

#include "cli.hpp"

namespace mqcli {
namespace {

struct CollideArgs {
  std::string a, b, output, structure, validate = "integrity";
  std::vector<float> transform;
  int threads = 0;
};

mq::Transform parse_transform(const std::vector<float>& m) {
  mq::Transform t;
  if (m.empty()) return t;
  if (m.size() != 16) throw UsageError("--transform-b takes 16 numbers (row-major 4x4), got " + std::to_string(m.size()));
  for (float x : m)
    if (!std::isfinite(x)) throw UsageError("--transform-b: non-finite matrix entry");
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) t.m[r][c] = m[4 * r + c];
  if (t.m[3][0] != 0 || t.m[3][1] != 0 || t.m[3][2] != 0 || t.m[3][3] != 1)
    throw UsageError("--transform-b: the bottom row must be 0 0 0 1");
  return t;
}

void run_collide(const CollideArgs& a) {
  const mq::Transform b_to_a = parse_transform(a.transform);
  const mq::BuildOptions build = scene_build_options(a.structure, a.threads);
  const OpenedScene sa = open_scene(a.a, build, a.structure, validation_of(a.validate));
  const OpenedScene sb = open_scene(a.b, build, a.structure, validation_of(a.validate));

  const auto start = std::chrono::steady_clock::now();
  const std::vector<mq::PrimPair> pairs =
      mq::collide(sa.scene, sb.scene, b_to_a, mq::QueryOptions{mq::Kernel::automatic, a.threads});
  const double seconds = seconds_since(start);
  write_records<mq::PrimPair>(a.output, pairs);

  std::printf("collide %s (%zu triangles) with %s (%zu triangles): %zu intersecting pairs in %.3f s\n", a.a.c_str(),
              sa.scene.mesh().triangle_count(), a.b.c_str(), sb.scene.mesh().triangle_count(), pairs.size(), seconds);
  JsonReport r("collide");
  r.add_run(pairs.size(), seconds, a.threads);
  double build_seconds = 0, load_seconds = 0;
  for (const OpenedScene* s : {&sa, &sb}) (s->loaded ? load_seconds : build_seconds) += s->seconds;
  if (!sa.loaded || !sb.loaded) r.add("build_seconds", build_seconds);
  if (sa.loaded || sb.loaded) r.add("load_seconds", load_seconds).add("validation", a.validate);
  r.add("triangles_a", static_cast<std::uint64_t>(sa.scene.mesh().triangle_count()));
  r.add("triangles_b", static_cast<std::uint64_t>(sb.scene.mesh().triangle_count()));
  r.add("structure", mq::to_string(sa.scene.structure()));
  r.print();
}

}  // namespace

void add_collide_command(CLI::App& app) {
  auto args = std::make_shared<CollideArgs>();
  CLI::App* cmd = app.add_subcommand("collide", "All intersecting triangle pairs between two meshes");
  cmd->add_option("A", args->a, "first mesh or tree file")->required();
  cmd->add_option("B", args->b, "second mesh or tree file")->required();
  cmd->add_option("-o,--output", args->output, "PAIRS file: 8-byte records prim_a prim_b, sorted")->required();
  cmd->add_option("--transform-b", args->transform, "row-major 4x4 matrix applied to B's vertices (16 numbers)")
      ->expected(16);
  add_structure_option(*cmd, args->structure, "structure to build for mesh files (default bvh)");
  add_validate_option(*cmd, args->validate);
  add_threads_option(*cmd, args->threads);
  cmd->callback([args] { run_collide(*args); });
}

}  // namespace mqcli
