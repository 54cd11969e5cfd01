// meshquery closest SCENE --points POINTS -o OUT [--max-dist D] [--threads N]
// POINTS: 12-byte records (float32 x y z); OUT: 32-byte records (mq::ClosestPoint: cx cy cz distance u v prim 0).
#include <cmath>
#include <cstdio>
#include <memory>

#include "cli.hpp"

namespace mqcli {
namespace {

struct ClosestArgs {
  std::string validate = "integrity";
  std::string scene, points, output, structure;
  float max_dist = mq::inf;
  int threads = 0;
};

void run_closest(const ClosestArgs& a) {
  if (!(a.max_dist >= 0.0f)) throw UsageError("--max-dist must be >= 0");
  const mq::BuildOptions build = scene_build_options(a.structure, a.threads);
  const std::vector<mq::Vec3> points = read_records<mq::Vec3>(a.points, "POINTS");
  const OpenedScene s = open_scene(a.scene, build, a.structure, validation_of(a.validate));

  std::vector<mq::ClosestPoint> out(points.size());
  const auto start = std::chrono::steady_clock::now();
  s.scene.closest_points(points, out, a.max_dist, mq::QueryOptions{mq::Kernel::automatic, a.threads});
  const double seconds = seconds_since(start);
  std::uint64_t found = 0;
  for (const mq::ClosestPoint& c : out) found += c.is_found();
  write_records<mq::ClosestPoint>(a.output, out);

  std::printf("closest points of %zu points on %s: %llu found, %.3f Mqueries/s\n", points.size(), a.scene.c_str(),
              static_cast<unsigned long long>(found), millions_per_second(points.size(), seconds));
  JsonReport r("closest");
  r.add_run(points.size(), seconds, a.threads).add_origin(s);
  r.add("found", found).add("max_dist", static_cast<double>(a.max_dist));
  r.add("structure", mq::to_string(s.scene.structure()));
  r.print();
}

}  // namespace

void add_closest_command(CLI::App& app) {
  auto args = std::make_shared<ClosestArgs>();
  CLI::App* cmd = app.add_subcommand("closest", "Closest point on the mesh for a batch of points");
  cmd->add_option("SCENE", args->scene, "mesh or tree file")->required();
  cmd->add_option("--points", args->points, "POINTS file: 12-byte records x y z")->required();
  cmd->add_option("-o,--output", args->output, "OUT file: 32-byte records cx cy cz distance u v prim 0")->required();
  cmd->add_option("--max-dist", args->max_dist, "search radius (default: unlimited)");
  add_structure_option(*cmd, args->structure);
  add_validate_option(*cmd, args->validate);
  add_threads_option(*cmd, args->threads);
  cmd->callback([args] { run_closest(*args); });
}

}  // namespace mqcli
