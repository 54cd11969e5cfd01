// meshquery trace SCENE --rays RAYS -o HITS [--occluded] [--kernel ...] [--structure ...] [--threads N]
// RAYS: 32-byte records (mq::Ray); HITS: 16-byte records (mq::Hit), or with --occluded 1 byte per ray.
#include <cstdio>
#include <memory>

#include "cli.hpp"

namespace mqcli {
namespace {

struct TraceArgs {
  std::string validate = "integrity";
  std::string scene, rays, output, kernel = "auto", structure;
  bool occluded = false;
  int threads = 0;
};

void run_trace(const TraceArgs& a) {
  const mq::BuildOptions build = scene_build_options(a.structure, a.threads);
  const mq::QueryOptions query{mq::parse_kernel(a.kernel), a.threads};
  const std::vector<mq::Ray> rays = read_records<mq::Ray>(a.rays, "RAYS");  // before the (slow) build
  const OpenedScene s = open_scene(a.scene, build, a.structure, validation_of(a.validate));

  const auto start = std::chrono::steady_clock::now();
  double seconds = 0;
  std::uint64_t hits_found = 0;
  if (a.occluded) {
    std::vector<std::uint8_t> out(rays.size());
    s.scene.occluded(rays, out, query);
    seconds = seconds_since(start);
    for (std::uint8_t o : out) hits_found += o;
    write_records<std::uint8_t>(a.output, out);
  } else {
    std::vector<mq::Hit> out(rays.size());
    s.scene.intersect(rays, out, query);
    seconds = seconds_since(start);
    for (const mq::Hit& h : out) hits_found += h.is_hit();
    write_records<mq::Hit>(a.output, out);
  }
  std::printf("traced %zu rays (%s) against %s: %llu %s, %.3f Mrays/s\n", rays.size(),
              a.occluded ? "any hit" : "closest hit", a.scene.c_str(), static_cast<unsigned long long>(hits_found),
              a.occluded ? "occluded" : "hits", millions_per_second(rays.size(), seconds));
  JsonReport r("trace");
  r.add_run(rays.size(), seconds, a.threads).add_origin(s);
  r.add("hits", hits_found).add("occluded", a.occluded ? "true" : "false");
  r.add("kernel", a.kernel).add("structure", mq::to_string(s.scene.structure())).add("width", s.scene.width());
  r.print();
}

}  // namespace

void add_trace_command(CLI::App& app) {
  auto args = std::make_shared<TraceArgs>();
  CLI::App* cmd = app.add_subcommand("trace", "Trace a batch of rays (closest hit, or any hit with --occluded)");
  cmd->add_option("SCENE", args->scene, "mesh or tree file")->required();
  cmd->add_option("--rays", args->rays, "RAYS file: 32-byte records ox oy oz dx dy dz tmin tmax")->required();
  cmd->add_option("-o,--output", args->output, "HITS file: 16-byte records t prim u v (or 1 byte with --occluded)")
      ->required();
  cmd->add_flag("--occluded", args->occluded, "any-hit queries: 1 byte per ray, 1 = occluded");
  add_kernel_option(*cmd, args->kernel);
  add_structure_option(*cmd, args->structure);
  add_validate_option(*cmd, args->validate);
  add_threads_option(*cmd, args->threads);
  cmd->callback([args] { run_trace(*args); });
}

}  // namespace mqcli
