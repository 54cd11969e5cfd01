// Closest-point cases: meshquery against Embree 3's rtcPointQuery (closest-point-on-triangle callback) and CGAL's
// AABB_tree closest_point_and_primitive, same points; the targets are for one thread.
// meshquery runs twice: the batch API (closest_points over the span: Morton order, each query seeded with the
// nearest of the recent points' winners) and single-point queries (closest_point per point, in the given order, as
// the references run); the answers are the same, so both ratios are reported.
// Inside/outside cases: the BVH's hierarchical winding number against the exact O(N) sum (the naive scene's), on
// the first points of the same set, one thread, answers checked point by point.
#include <map>
#include <memory>
#include <set>

#include <tbb/global_control.h>

#include "bench_cases.hpp"
#include "bench_compare.hpp"
#include "bench_context.hpp"
#include "bench_registry.hpp"

#if MQB_HAVE_CGAL
#include "ref_cgal.hpp"
#endif

namespace mqb {
namespace {

constexpr std::size_t kCheckPoints = 1024;

void queries_counter(benchmark::State& st, std::size_t n) {
  st.counters["queries/s"] = benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate);
}

float tolerance(const std::string& scene) { return 1e-5f * mq::length(bench_mesh(scene).bounds().extent()); }

bool first_time(const std::string& name) {
  static std::set<std::string> seen;
  return seen.insert(name).second;
}

#if MQB_HAVE_CGAL
// One CGAL tree at a time (the current scene's).
const CgalRef& cgal_scene(const std::string& scene) {
  static std::string current;
  static std::unique_ptr<CgalRef> tree;
  if (current != scene || !tree) {
    tree.reset();
    tree = std::make_unique<CgalRef>(bench_mesh(scene));
    current = scene;
  }
  return *tree;
}
#endif

// Reference closest points on the first kCheckPoints points: Embree's, else CGAL's, else none.
const std::vector<mq::ClosestPoint>* reference(const std::string& scene, std::string& ref_name) {
  static std::map<std::string, std::vector<mq::ClosestPoint>> cache;
  const auto& pts = query_points(scene);
  const std::span<const mq::Vec3> sample(pts.data(), std::min(pts.size(), kCheckPoints));
#if MQB_HAVE_EMBREE
  ref_name = "embree rtcPointQuery";
  auto [it, fresh] = cache.try_emplace(scene, sample.size());
  if (fresh) embree_scene(scene, EmbreeQuality::medium, false).closest_points(sample, it->second, 1);
  return &it->second;
#elif MQB_HAVE_CGAL
  ref_name = "cgal AABB_tree";
  auto [it, fresh] = cache.try_emplace(scene, sample.size());
  if (fresh) cgal_scene(scene).closest_points(sample, it->second);
  return &it->second;
#else
  (void)sample;
  ref_name.clear();
  return nullptr;
#endif
}

void check(const std::string& name, const std::string& scene, const std::vector<mq::ClosestPoint>& mine) {
  std::string ref_name;
  const auto* ref = reference(scene, ref_name);
  if (!ref) return record_check(name, 0, 0, "no reference available");
  const Comparison c = compare_closest(std::span(mine).first(ref->size()), *ref, tolerance(scene));
  record_check(name + " vs " + ref_name, c.checked, c.mismatches, c.detail);
}

std::string add_mq_closest(const std::string& scene, mq::Structure structure, int width, int threads,
                           bool single = false) {
  const std::string label = "mq." + structure_label(structure, width) + (single ? ".single" : "");
  const std::string name = case_name("closest", scene, label, threads);
  add_case(name, [=](benchmark::State& st) {
    const auto& pts = query_points(scene);
    const MqScene& ms = mq_scene(scene, structure, width);
    if (!ms.scene) return st.SkipWithError(("meshquery: " + ms.error).c_str());
    std::vector<mq::ClosestPoint> out(pts.size());
    const mq::QueryOptions opt{.threads = threads};
    auto run = [&] {
      if (!single) return ms.scene->closest_points(pts, out, mq::inf, opt);
      for (std::size_t i = 0; i < pts.size(); ++i) out[i] = ms.scene->closest_point(pts[i]);
    };
    if (first_time(name)) {
      if (!try_mq(st, run)) return;
      check(name, scene, out);
    }
    for (auto _ : st) {
      run();
      benchmark::ClobberMemory();
    }
    queries_counter(st, pts.size());
  });
  return name;
}

#if MQB_HAVE_EMBREE
std::string add_embree_closest(const std::string& scene, int threads) {
  const std::string name = case_name("closest", scene, "embree.rtcPointQuery", threads);
  add_case(name, [=](benchmark::State& st) {
    const auto& pts = query_points(scene);
    const EmbreeRef& e = embree_scene(scene, EmbreeQuality::medium, false);
    std::vector<mq::ClosestPoint> out(pts.size());
    for (auto _ : st) {
      e.closest_points(pts, out, threads);
      benchmark::ClobberMemory();
    }
    queries_counter(st, pts.size());
  });
  return name;
}
#endif

#if MQB_HAVE_CGAL
std::string add_cgal_closest(const std::string& scene) {
  const std::string name = case_name("closest", scene, "cgal.AABB_tree", 1);
  add_case(name, [=](benchmark::State& st) {
    const auto& pts = query_points(scene);
    const CgalRef& tree = cgal_scene(scene);
    std::vector<mq::ClosestPoint> out(pts.size());
#if MQB_HAVE_EMBREE
    if (first_time(name)) {
      tree.closest_points(pts, out);
      check(name, scene, out);  // the two references against each other
    }
#endif
    for (auto _ : st) {
      tree.closest_points(pts, out);
      benchmark::ClobberMemory();
    }
    queries_counter(st, pts.size());
  });
  return name;
}
#endif

/// The points of the inside cases: few, since the exact sum costs O(triangles) per point.
std::span<const mq::Vec3> inside_points(const std::string& scene) {
  const auto& pts = query_points(scene);
  return std::span(pts).first(std::min<std::size_t>(pts.size(), config().quick ? 32 : 256));
}

std::string add_mq_inside(const std::string& scene, mq::Structure structure, int width) {
  const std::string label = structure == mq::Structure::naive ? "mq.exact_sum" : "mq." + structure_label(structure, width);
  const std::string name = case_name("inside", scene, label, 1);
  add_case(name, [=](benchmark::State& st) {
    const tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
    const std::span<const mq::Vec3> pts = inside_points(scene);
    const MqScene& ms = mq_scene(scene, structure, width);
    if (!ms.scene) return st.SkipWithError(("meshquery: " + ms.error).c_str());
    std::vector<std::uint8_t> out(pts.size());
    auto run = [&] {
      for (std::size_t i = 0; i < pts.size(); ++i) out[i] = ms.scene->contains(pts[i]) ? 1 : 0;
    };
    if (first_time(name)) {
      if (!try_mq(st, run)) return;  // also computes the BVH's moments, outside the timing
      if (structure != mq::Structure::naive) {
        const MqScene& exact = mq_scene(scene, mq::Structure::naive, 1);
        std::size_t bad = 0;
        for (std::size_t i = 0; i < pts.size(); ++i) bad += out[i] != (exact.scene->contains(pts[i]) ? 1 : 0);
        record_check(name + " vs exact winding sum", pts.size(), bad, "inside/outside " + std::to_string(bad));
      }
    }
    for (auto _ : st) {
      run();
      benchmark::ClobberMemory();
    }
    queries_counter(st, pts.size());
  });
  return name;
}

}  // namespace

void register_closest_cases(const SceneCases& s) {
  using mq::Structure;
  const std::string& sc = s.scene;
  const std::string b4 = add_mq_closest(sc, Structure::bvh, 4, 1);
  const std::string b8 = add_mq_closest(sc, Structure::bvh, 8, 1);
  const std::string b8_single = add_mq_closest(sc, Structure::bvh, 8, 1, true);
  std::string kd;
  if (!s.big) kd = add_mq_closest(sc, Structure::kdtree, 1, 1);
#if MQB_HAVE_EMBREE
  const std::string e1 = add_embree_closest(sc, 1);
  add_ratio("closest bvh4 batch vs rtcPointQuery, " + sc + " t1", b4, e1, 10);
  add_ratio("closest bvh8 batch vs rtcPointQuery, " + sc + " t1", b8, e1, 10);
  add_ratio("closest bvh8 single-point vs rtcPointQuery, " + sc + " t1", b8_single, e1, 10);
  if (!kd.empty()) add_ratio("closest kdtree vs rtcPointQuery, " + sc + " t1", kd, e1, 0);
#endif
#if MQB_HAVE_CGAL
  if (!s.big) {
    const std::string c1 = add_cgal_closest(sc);
    add_ratio("closest bvh4 batch vs CGAL AABB_tree, " + sc + " t1", b4, c1, 30);
    add_ratio("closest bvh8 batch vs CGAL AABB_tree, " + sc + " t1", b8, c1, 30);
    add_ratio("closest bvh8 single-point vs CGAL AABB_tree, " + sc + " t1", b8_single, c1, 30);
  }
#endif
  if (!s.big) {
    const std::string exact = add_mq_inside(sc, Structure::naive, 1);
    add_ratio("inside bvh8 hierarchical vs exact winding sum, " + sc + " t1", add_mq_inside(sc, Structure::bvh, 8),
              exact, 0);
    add_ratio("inside bvh4 hierarchical vs exact winding sum, " + sc + " t1", add_mq_inside(sc, Structure::bvh, 4),
              exact, 0);
  }
  const std::vector<int> ts = thread_counts();
  if (ts.size() > 1) {
    const int n = ts.back();
    const std::string bn = add_mq_closest(sc, Structure::bvh, 8, n);
    add_ratio("closest bvh8 " + std::to_string(n) + " threads vs 1, " + sc, bn, b8, 1.9);
#if MQB_HAVE_EMBREE
    const std::string en = add_embree_closest(sc, n);
    add_ratio("closest bvh8 batch vs rtcPointQuery, " + sc + " t" + std::to_string(n), bn, en, 10);
#endif
  }
}

}  // namespace mqb
