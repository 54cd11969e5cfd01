// Mesh-mesh cases: all intersecting triangle pairs between a mesh and a rotated, shifted copy of itself, with the
// rigid transform passed to the query (not baked into the copy). meshquery's collide against FCL's collide
// (BVHModel<OBBRSS>, all contacts); query alone on prebuilt trees, and build of both trees plus query.
#include <cmath>
#include <set>

#include "bench_cases.hpp"
#include "bench_compare.hpp"
#include "bench_context.hpp"
#include "bench_registry.hpp"

#if MQB_HAVE_FCL
#include "ref_fcl.hpp"
#endif

namespace mqb {
namespace {

// Rotation by 25 degrees about the y axis through the box centre, then a shift of 3% of the diagonal along x.
mq::Transform overlap_transform(const BenchMesh& m) {
  const mq::Aabb b = m.bounds();
  const mq::Vec3 c = (b.lo + b.hi) * 0.5f;
  const float a = 25.0f * 3.14159265f / 180.0f, cs = std::cos(a), sn = std::sin(a);
  const float shift = 0.03f * mq::length(b.extent());
  mq::Transform t;
  const float r[3][3] = {{cs, 0, sn}, {0, 1, 0}, {-sn, 0, cs}};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) t.m[i][j] = r[i][j];
    // p' = R (p - c) + c + shift * x
    t.m[i][3] = c[i] - (r[i][0] * c.x + r[i][1] * c.y + r[i][2] * c.z) + (i == 0 ? shift : 0.0f);
  }
  return t;
}

bool first_time(const std::string& name) {
  static std::set<std::string> seen;
  return seen.insert(name).second;
}

void pairs_counter(benchmark::State& st, std::size_t tris) {
  st.counters["Mtris/s"] = benchmark::Counter(2.0 * static_cast<double>(tris) / 1e6, benchmark::Counter::kIsIterationInvariantRate);
}

#if MQB_HAVE_FCL
const FclRef& fcl_scene(const std::string& scene) {
  static std::string current;
  static std::unique_ptr<FclRef> model;
  if (current != scene || !model) {
    model.reset();
    model = std::make_unique<FclRef>(bench_mesh(scene));
    current = scene;
  }
  return *model;
}

const std::vector<mq::PrimPair>& fcl_pairs(const std::string& scene) {
  static std::string current;
  static std::vector<mq::PrimPair> pairs;
  if (current != scene) {
    const FclRef& f = fcl_scene(scene);
    pairs = FclRef::collide(f, f, overlap_transform(bench_mesh(scene)));
    current = scene;
  }
  return pairs;
}
#endif

std::string add_mq_collide(const std::string& scene, int width, int threads, bool with_build,
                           mq::BuildQuality quality = mq::BuildQuality::standard) {
  const std::string fast = quality == mq::BuildQuality::fast ? ".fast" : "";
  const std::string name =
      case_name(with_build ? "build+collide" : "collide", scene, "mq.bvh" + std::to_string(width) + fast, threads);
  add_case(name, [=](benchmark::State& st) {
    const mq::Mesh& mesh = mq_mesh(scene);
    const mq::Transform t = overlap_transform(bench_mesh(scene));
    const mq::QueryOptions opt{.threads = threads};
    const mq::BuildOptions bopt{.structure = mq::Structure::bvh, .width = width, .threads = threads,
                                .quality = quality};
    std::vector<mq::PrimPair> pairs;
    const MqScene& ms = mq_scene(scene, mq::Structure::bvh, width);
    if (!ms.scene) return st.SkipWithError(("meshquery: " + ms.error).c_str());
    if (first_time(name)) {
      if (!try_mq(st, [&] { pairs = mq::collide(*ms.scene, *ms.scene, t, opt); })) return;
#if MQB_HAVE_FCL
      const Comparison c = compare_pairs(pairs, fcl_pairs(scene));
      record_check(name + " vs fcl", c.checked, c.mismatches, c.detail);
#endif
    }
    for (auto _ : st) {
      if (with_build) {
        const mq::Scene a = mq::Scene::build(mesh, bopt);
        const mq::Scene b = mq::Scene::build(mesh, bopt);
        pairs = mq::collide(a, b, t, opt);
      } else {
        pairs = mq::collide(*ms.scene, *ms.scene, t, opt);
      }
      benchmark::DoNotOptimize(pairs.data());
    }
    pairs_counter(st, mesh.triangle_count());
    st.counters["pairs"] = static_cast<double>(pairs.size());
  });
  return name;
}

#if MQB_HAVE_FCL
std::string add_fcl_collide(const std::string& scene, bool with_build) {
  const std::string name = case_name(with_build ? "build+collide" : "collide", scene, "fcl.OBBRSS", 1);
  add_case(name, [=](benchmark::State& st) {
    const BenchMesh& mesh = bench_mesh(scene);
    const mq::Transform t = overlap_transform(mesh);
    const FclRef& f = fcl_scene(scene);
    std::vector<mq::PrimPair> pairs;
    for (auto _ : st) {
      if (with_build) {
        const FclRef a(mesh), b(mesh);
        pairs = FclRef::collide(a, b, t);
      } else {
        pairs = FclRef::collide(f, f, t);
      }
      benchmark::DoNotOptimize(pairs.data());
    }
    pairs_counter(st, mesh.triangle_count());
    st.counters["pairs"] = static_cast<double>(pairs.size());
  });
  return name;
}
#endif

}  // namespace

void register_collide_cases(const SceneCases& s) {
  const std::string& sc = s.scene;
  for (bool with_build : {false, true}) {
    const std::string m8 = add_mq_collide(sc, 8, 1, with_build);
    const std::string m4 = add_mq_collide(sc, 4, 1, with_build);
    // Build + collide with the fast (Morton-order) build, the one meant for a query run once per build: the
    // target row. The standard (binned SAH) build's rows stay for comparison, without a target (bench/NOTES.md).
    std::string f8, f4;
    if (with_build) {
      f8 = add_mq_collide(sc, 8, 1, true, mq::BuildQuality::fast);
      f4 = add_mq_collide(sc, 4, 1, true, mq::BuildQuality::fast);
    }
#if MQB_HAVE_FCL
    const std::string f = add_fcl_collide(sc, with_build);
    const std::string what = with_build ? "build+collide" : "collide";
    const double target = with_build ? 0 : 3;
    add_ratio(what + " bvh8 vs FCL OBBRSS, " + sc + " t1", m8, f, target);
    add_ratio(what + " bvh4 vs FCL OBBRSS, " + sc + " t1", m4, f, target);
    if (with_build) {
      add_ratio("build+collide bvh8 fast build vs FCL OBBRSS, " + sc + " t1", f8, f, 20);
      add_ratio("build+collide bvh4 fast build vs FCL OBBRSS, " + sc + " t1", f4, f, 20);
    }
#endif
  }
  const std::vector<int> ts = thread_counts();
  if (ts.size() > 1) {
    const std::string mn = add_mq_collide(sc, 8, ts.back(), false);
    add_ratio("collide bvh8 " + std::to_string(ts.back()) + " threads vs 1, " + sc, mn,
              case_name("collide", sc, "mq.bvh8", 1), 0);
  }
}

}  // namespace mqb
