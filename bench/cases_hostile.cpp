// Hostile-ray cases (RELIABILITY.md: "NaN and inf rays: misses, costing about what a normal ray costs"): a batch of
// NaN/inf rays against a batch of normal random rays of the same size on the same scene and structure, one thread.
// The ratio table lists time(normal) / time(hostile): about 1 or more means a hostile ray costs no more than a
// normal one (target 1). tests/test_nan_rays.cpp shows without timing that such rays never read the tree.
#include <limits>
#include <set>

#include "bench_cases.hpp"
#include "bench_context.hpp"
#include "bench_registry.hpp"

namespace mqb {
namespace {

// The scene's random rays, each poisoned in one of eight ways (NaN or inf in origin, direction or t-range, all
// NaN, a zero direction), cycling, so every batch of 8 or 16 mixes them like a damaged input file would.
std::vector<mq::Ray> hostile_rays(const std::vector<mq::Ray>& normal) {
  const float qnan = std::numeric_limits<float>::quiet_NaN();
  std::vector<mq::Ray> out = normal;
  for (std::size_t i = 0; i < out.size(); ++i) {
    mq::Ray& r = out[i];
    switch (i % 8) {
      case 0: r.origin.x = qnan; break;
      case 1: r.direction.y = qnan; break;
      case 2: r.origin.z = mq::inf; break;
      case 3: r.direction.x = -mq::inf; break;
      case 4: r.tmin = qnan; break;
      case 5: r.tmax = qnan; break;
      case 6: r = {{qnan, qnan, qnan}, {qnan, qnan, qnan}, qnan, qnan}; break;
      default: r.direction = {0, 0, 0}; break;
    }
  }
  return out;
}

const std::vector<mq::Ray>& rays_for(const std::string& scene, bool hostile) {
  static std::string cached_scene;
  static std::vector<mq::Ray> cached;
  if (!hostile) return query_rays(scene, "random");
  if (cached_scene != scene) {
    cached = hostile_rays(query_rays(scene, "random"));
    cached_scene = scene;
  }
  return cached;
}

std::string add_hostile_case(const std::string& scene, mq::Structure structure, int width, mq::Kernel kernel,
                             bool hostile) {
  const std::string impl = "mq." + structure_label(structure, width) + "." + mq::to_string(kernel);
  const std::string name = case_name(hostile ? "trace.hostile" : "trace.normal", scene, impl, 1);
  add_case(name, [=](benchmark::State& st) {
    const std::vector<mq::Ray>& rays = rays_for(scene, hostile);
    const MqScene& ms = mq_scene(scene, structure, width);
    if (!ms.scene) return st.SkipWithError(("meshquery: " + ms.error).c_str());
    const mq::QueryOptions opt{.kernel = kernel, .threads = 1};
    std::vector<mq::Hit> hits(rays.size());
    if (!try_mq(st, [&] { ms.scene->intersect(rays, hits, opt); })) return;
    static std::set<std::string> checked;
    if (hostile && checked.insert(name).second) {
      std::size_t hit = 0;
      for (const mq::Hit& h : hits) hit += h.is_hit() || h.t != mq::inf;
      record_check(name + ": every hostile ray misses", hits.size(), hit, "hits " + std::to_string(hit));
    }
    for (auto _ : st) {
      ms.scene->intersect(rays, hits, opt);
      benchmark::ClobberMemory();
    }
    st.counters["Mrays/s"] =
        benchmark::Counter(static_cast<double>(rays.size()) / 1e6, benchmark::Counter::kIsIterationInvariantRate);
  });
  return name;
}

}  // namespace

void register_hostile_cases(const SceneCases& s) {
  struct Variant {
    mq::Structure structure;
    int width;
    mq::Kernel kernel;
  };
  std::vector<Variant> variants = {{mq::Structure::bvh, 8, mq::Kernel::automatic},
                                   {mq::Structure::bvh, 8, mq::Kernel::single},
                                   {mq::Structure::bvh, 4, mq::Kernel::single},
                                   {mq::Structure::bvh, 8, mq::Kernel::packet16}};
  if (!s.big) variants.push_back({mq::Structure::kdtree, 1, mq::Kernel::single});
  for (const Variant& v : variants) {
    const std::string normal = add_hostile_case(s.scene, v.structure, v.width, v.kernel, false);
    const std::string hostile = add_hostile_case(s.scene, v.structure, v.width, v.kernel, true);
    add_ratio("NaN/inf rays cost at most a normal ray's (time normal / time hostile), " + structure_label(v.structure, v.width) +
                  "." + mq::to_string(v.kernel) + " random " + s.scene + " t1",
              hostile, normal, 1.0);
  }
}

}  // namespace mqb
