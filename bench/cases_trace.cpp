// Ray cases: camera rays (closest hit, single and packet kernels), incoherent random rays (closest hit and any
// hit), shadow rays (any hit); meshquery's BVH4/BVH8/KD-tree against Embree 3 on the same rays and threads.
#include <map>
#include <optional>
#include <set>

#include "bench_cases.hpp"
#include "bench_compare.hpp"
#include "bench_context.hpp"
#include "bench_registry.hpp"

namespace mqb {
namespace {

constexpr std::size_t kCheckRays = 16384;

struct MqVariant {
  mq::Structure structure;
  int width;
  mq::Kernel kernel;
  std::optional<TreeSource> image = std::nullopt;  // set: the BVH8 tree-file image of that builder's tree (mq_bvh8_image)
  std::string label() const {
    std::string l = "mq." + structure_label(structure, width) + "." + mq::to_string(kernel);
    if (image) l += *image == TreeSource::embree ? ".embree_tree" : ".own_tree";
    return l;
  }
};

float scene_tolerance(const std::string& scene) { return 1e-5f * mq::length(bench_mesh(scene).bounds().extent()); }

// Once per case name: the framework calls a case function several times while it sizes the iteration count.
bool first_time(const std::string& name) {
  static std::set<std::string> seen;
  return seen.insert(name).second;
}

// The reference answers on the strided sample of a ray set: Embree's rtcIntersect1 / rtcOccluded1 when
// available, otherwise meshquery's naive baseline on a small sample of a small scene (or nothing).
struct Reference {
  std::vector<std::size_t> index;  // which rays were sampled
  std::vector<mq::Hit> hits;
  std::vector<std::uint8_t> occluded;
  std::string name;
};

const Reference* reference_for(const std::string& scene, const std::string& kind, bool any_hit) {
  static std::map<std::string, Reference> cache;
  const std::string key = scene + "/" + kind + (any_hit ? "/any" : "/closest");
  if (auto it = cache.find(key); it != cache.end()) return it->second.name.empty() ? nullptr : &it->second;
  const auto& rays = query_rays(scene, kind);
  Reference ref;
  std::size_t max_count = kCheckRays;
#if !MQB_HAVE_EMBREE
  max_count = bench_mesh(scene).triangle_count() <= 100000 ? 256 : 0;
#endif
  if (max_count > 0) {
    const std::size_t step = rays.size() > max_count ? (rays.size() + max_count - 1) / max_count : 1;
    std::vector<mq::Ray> sample;
    for (std::size_t i = 0; i < rays.size(); i += step) ref.index.push_back(i), sample.push_back(rays[i]);
    ref.hits.resize(sample.size());
    ref.occluded.resize(sample.size());
#if MQB_HAVE_EMBREE
    const EmbreeRef& e = embree_scene(scene, EmbreeQuality::medium, false);
    if (any_hit)
      e.occluded1(sample, ref.occluded, 1);
    else
      e.intersect1(sample, ref.hits, 1, false);
    ref.name = "embree rtcIntersect1";
    if (any_hit) ref.name = "embree rtcOccluded1";
#else
    try {
      const mq::Scene naive = mq::Scene::build(mq_mesh(scene), {.structure = mq::Structure::naive});
      if (any_hit)
        naive.occluded(sample, ref.occluded, {.threads = 1});
      else
        naive.intersect(sample, ref.hits, {.threads = 1});
      ref.name = "mq naive";
    } catch (const std::exception&) {
      ref.name.clear();
    }
#endif
  }
  auto& slot = cache.emplace(key, std::move(ref)).first->second;
  return slot.name.empty() ? nullptr : &slot;
}

void check_hits(const std::string& what, const std::string& scene, const std::string& kind,
                const std::vector<mq::Hit>& hits) {
  const Reference* ref = reference_for(scene, kind, false);
  if (!ref) {
    record_check(what, 0, 0, "no reference available");
    return;
  }
  std::vector<mq::Hit> mine;
  for (std::size_t i : ref->index) mine.push_back(hits[i]);
  const Comparison c = compare_hits(mine, ref->hits, scene_tolerance(scene));
  record_check(what + " vs " + ref->name, c.checked, c.mismatches, c.detail);
}

void check_occluded(const std::string& what, const std::string& scene, const std::string& kind,
                    const std::vector<std::uint8_t>& occ) {
  const Reference* ref = reference_for(scene, kind, true);
  if (!ref) {
    record_check(what, 0, 0, "no reference available");
    return;
  }
  std::vector<std::uint8_t> mine;
  for (std::size_t i : ref->index) mine.push_back(occ[i]);
  const Comparison c = compare_occluded(mine, ref->occluded);
  record_check(what + " vs " + ref->name, c.checked, c.mismatches, c.detail);
}

void rays_counter(benchmark::State& st, std::size_t n) {
  st.counters["Mrays/s"] = benchmark::Counter(static_cast<double>(n) / 1e6, benchmark::Counter::kIsIterationInvariantRate);
}

// A meshquery closest-hit (any_hit = false) or any-hit case.
std::string add_mq_case(const std::string& kind, const std::string& scene, const MqVariant& v, int threads,
                        bool any_hit) {
  const std::string name = case_name((any_hit ? "occluded." : "trace.") + kind, scene, v.label(), threads);
  add_case(name, [=](benchmark::State& st) {
    const auto& rays = query_rays(scene, kind);
    const MqScene& ms = v.image ? mq_bvh8_image(scene, *v.image) : mq_scene(scene, v.structure, v.width);
    if (!ms.scene) return st.SkipWithError(("meshquery: " + ms.error).c_str());
    const mq::QueryOptions opt{.kernel = v.kernel, .threads = threads};
    std::vector<mq::Hit> hits(rays.size());
    std::vector<std::uint8_t> occ(rays.size());
    auto run = [&] {
      if (any_hit)
        ms.scene->occluded(rays, occ, opt);
      else
        ms.scene->intersect(rays, hits, opt);
    };
    // The framework calls a case several times while it sizes the iteration count: warm up and check once.
    if (first_time(name)) {
      if (!try_mq(st, run)) return;
      any_hit ? check_occluded(name, scene, kind, occ) : check_hits(name, scene, kind, hits);
    }
    for (auto _ : st) {
      run();
      benchmark::ClobberMemory();
    }
    rays_counter(st, rays.size());
    if (v.image) {  // the tree's SAH cost (meshquery's metric, the same formula for either builder's tree)
      const mq::SceneStats stats = ms.scene->stats();
      st.counters["tree SAH"] = stats.sah_cost;
      st.counters["nodes"] = static_cast<double>(stats.nodes);
    }
  }, v.image ? 3 : 1);  // tree-quality cases: the fastest of 3 repetitions on both sides of the ratio
  return name;
}

#if MQB_HAVE_EMBREE
// An Embree case: api is "rtcIntersect1", "rtcIntersect8", "rtcIntersect16" or "rtcOccluded1".
std::string add_embree_case(const std::string& kind, const std::string& scene, const std::string& api, bool robust,
                            int threads) {
  const bool any_hit = api == "rtcOccluded1";
  const std::string impl = std::string("embree") + (robust ? ".robust." : ".") + api;
  const std::string name = case_name((any_hit ? "occluded." : "trace.") + kind, scene, impl, threads);
  add_case(name, [=](benchmark::State& st) {
    const auto& rays = query_rays(scene, kind);
    const EmbreeRef& e = embree_scene(scene, EmbreeQuality::medium, robust);
    const bool coherent = kind == "camera";
    std::vector<mq::Hit> hits(rays.size());
    std::vector<std::uint8_t> occ(rays.size());
    auto run = [&] {
      if (api == "rtcIntersect1") e.intersect1(rays, hits, threads, coherent);
      if (api == "rtcIntersect8") e.intersect8(rays, hits, threads, coherent);
      if (api == "rtcIntersect16") e.intersect16(rays, hits, threads, coherent);
      if (api == "rtcOccluded1") e.occluded1(rays, occ, threads);
    };
    if (first_time(name)) {
      run();
      // Packets and the robust flag against plain rtcIntersect1: checks the harness, shows what robust changes.
      if (!any_hit && (api != "rtcIntersect1" || robust)) check_hits(name, scene, kind, hits);
    }
    for (auto _ : st) {
      run();
      benchmark::ClobberMemory();
    }
    rays_counter(st, rays.size());
  });
  return name;
}
#endif

}  // namespace

void register_trace_cases(const SceneCases& s) {
  using mq::Kernel;
  using mq::Structure;
  const std::string& sc = s.scene;
  const std::vector<int> ts = thread_counts();
  for (int t : ts) {
    // Camera rays, closest hit.
    // All threads: BVH8 only (the widths are compared on one thread).
    const std::vector<int> widths = t == 1 ? std::vector<int>{4, 8} : std::vector<int>{8};
    std::map<std::string, std::string> mq_names;
    for (int w : widths)
      for (Kernel k : {Kernel::single, Kernel::packet8, Kernel::packet16})
        if (!(w == 4 && k == Kernel::packet8))
          mq_names[std::to_string(w) + mq::to_string(k)] = add_mq_case("camera", sc, {Structure::bvh, w, k}, t, false);
    const std::string mq_auto = add_mq_case("camera", sc, {Structure::bvh, 8, Kernel::automatic}, t, false);
    std::string kd;
    if (!s.big && t == 1) kd = add_mq_case("camera", sc, {Structure::kdtree, 1, Kernel::single}, t, false);
#if MQB_HAVE_EMBREE
    const std::string e1 = add_embree_case("camera", sc, "rtcIntersect1", false, t);
    const std::string e8 = add_embree_case("camera", sc, "rtcIntersect8", false, t);
    const std::string e16 = add_embree_case("camera", sc, "rtcIntersect16", false, t);
    const std::string tag = " camera " + sc + " t" + std::to_string(t);
    for (int w : widths) {
      const std::string W = std::to_string(w);
      add_ratio("bvh" + W + " single vs rtcIntersect1," + tag, mq_names[W + "single"], e1, 1.2);
      if (w == 8) add_ratio("bvh" + W + " packet8 vs rtcIntersect8," + tag, mq_names[W + "packet8"], e8, 0);
      add_ratio("bvh" + W + " packet16 vs rtcIntersect16," + tag, mq_names[W + "packet16"], e16, 1.2);
    }
    add_ratio("bvh8 auto vs rtcIntersect16," + tag, mq_auto, e16, 0);
    if (!kd.empty()) add_ratio("kdtree single vs rtcIntersect1," + tag, kd, e1, 0);
    if (!s.big && t == 1) add_embree_case("camera", sc, "rtcIntersect1", true, t);
#endif
    // Random rays: closest hit and any hit; shadow rays: any hit.
    for (bool any_hit : {false, true}) {
      const std::string m4 = t == 1 ? add_mq_case("random", sc, {Structure::bvh, 4, Kernel::single}, t, any_hit) : "";
      const std::string m8 = add_mq_case("random", sc, {Structure::bvh, 8, Kernel::single}, t, any_hit);
      std::string kdr;
      if (!s.big && t == 1) kdr = add_mq_case("random", sc, {Structure::kdtree, 1, Kernel::single}, t, any_hit);
#if MQB_HAVE_EMBREE
      const std::string api = any_hit ? "rtcOccluded1" : "rtcIntersect1";
      const std::string e = add_embree_case("random", sc, api, false, t);
      const std::string tag = " random " + sc + " t" + std::to_string(t);
      if (!m4.empty())
        add_ratio("bvh4 " + std::string(any_hit ? "any hit" : "closest") + " vs " + api + "," + tag, m4, e, 1.2);
      add_ratio("bvh8 " + std::string(any_hit ? "any hit" : "closest") + " vs " + api + "," + tag, m8, e, 1.2);
      if (!kdr.empty()) add_ratio("kdtree vs " + api + "," + tag, kdr, e, 0);
      if (!any_hit && !s.big && t == 1) {
        const std::string er = add_embree_case("random", sc, api, true, t);
        add_ratio("bvh8 closest vs robust rtcIntersect1," + tag, m8, er, 0);
      }
#endif
    }
    const std::string s4 = t == 1 ? add_mq_case("shadow", sc, {Structure::bvh, 4, Kernel::single}, t, true) : "";
    const std::string s8 = add_mq_case("shadow", sc, {Structure::bvh, 8, Kernel::single}, t, true);
#if MQB_HAVE_EMBREE
    const std::string es = add_embree_case("shadow", sc, "rtcOccluded1", false, t);
    if (!s4.empty()) add_ratio("bvh4 any hit vs rtcOccluded1, shadow " + sc + " t" + std::to_string(t), s4, es, 1.2);
    add_ratio("bvh8 any hit vs rtcOccluded1, shadow " + sc + " t" + std::to_string(t), s8, es, 1.2);
#endif
  }
  // Tree quality (issue 3, "equal or better trace speed on the result"): meshquery's BVH8 single-ray kernel on
  // Embree's tree and on meshquery's, both loaded from tree-file images, one thread. > 1: meshquery's tree traces
  // faster.
  for (const auto& [kind, any_hit] : {std::pair<std::string, bool>{"camera", false}, {"random", false},
                                      {"random", true}, {"shadow", true}}) {
    const std::string own = add_mq_case(kind, sc, {Structure::bvh, 8, Kernel::single, TreeSource::meshquery}, 1, any_hit);
    const std::string emb = add_mq_case(kind, sc, {Structure::bvh, 8, Kernel::single, TreeSource::embree}, 1, any_hit);
    add_ratio(std::string("bvh8 single on Embree's tree vs on meshquery's, ") + (any_hit ? "any hit " : "closest ") +
                  kind + " " + sc + " t1",
              own, emb, 1.0);
  }
  // Thread scaling of meshquery itself.
  if (ts.size() > 1) {
    const int n = ts.back();
    const std::string N = std::to_string(n);
    for (const char* impl : {"mq.bvh8.single", "mq.bvh8.packet16"})
      add_ratio(std::string(impl) + " " + N + " threads vs 1, camera " + sc, case_name("trace.camera", sc, impl, n),
                case_name("trace.camera", sc, impl, 1), 1.9);
    add_ratio("mq.bvh8.single " + N + " threads vs 1, random " + sc, case_name("trace.random", sc, "mq.bvh8.single", n),
              case_name("trace.random", sc, "mq.bvh8.single", 1), 1.9);
  }
}

}  // namespace mqb
