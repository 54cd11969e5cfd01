// KD-tree: structure invariants (every triangle referenced from every leaf it touches, duplication budget, bounded
// depth, determinism across thread counts) and every query answered exactly like the naive baseline.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "kdtree/kd_builder.hpp"
#include "kdtree/kd_clip.hpp"
#include "kdtree/kd_events.hpp"
#include "kdtree/kd_sah.hpp"
#include "kdtree/kdtree_scene.hpp"
#include "support/scenes.hpp"

using namespace mq;

namespace {

BuildOptions kd_options(int threads = 0) {
  BuildOptions o;
  o.structure = Structure::kdtree;
  o.threads = threads;
  return o;
}

const detail::KdTreeScene& kd_of(const Scene& s) {
  const auto* kd = dynamic_cast<const detail::KdTreeScene*>(&s.impl());
  REQUIRE(kd != nullptr);
  return *kd;
}

std::size_t finite_triangles(const Mesh& m) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < m.triangle_count(); ++i) n += m.is_finite_triangle(i) ? 1 : 0;
  return n;
}

struct LeafInfo {
  Aabb box;
  std::uint32_t first, count;
};

// All leaves with their boxes, checking node indices on the way.
std::vector<LeafInfo> leaves_of(const detail::KdTreeArrays& a) {
  std::vector<LeafInfo> out;
  if (a.nodes.empty()) return out;
  std::vector<std::pair<std::uint32_t, Aabb>> stack{{0u, a.bounds}};
  while (!stack.empty()) {
    auto [i, box] = stack.back();
    stack.pop_back();
    REQUIRE(i < a.nodes.size());
    const detail::KdNode& n = a.nodes[i];
    if (n.is_leaf()) {
      REQUIRE(std::uint64_t(n.first()) + n.count() <= a.prim_indices.size());
      out.push_back({box, n.first(), n.count()});
      continue;
    }
    REQUIRE(n.above_child() > i + 1);
    const float s = n.split();
    CHECK(s > box.lo[n.axis()]);
    CHECK(s < box.hi[n.axis()]);
    Aabb below = box, above = box;
    if (n.axis() == 0) below.hi.x = above.lo.x = s;
    if (n.axis() == 1) below.hi.y = above.lo.y = s;
    if (n.axis() == 2) below.hi.z = above.lo.z = s;
    stack.push_back({n.above_child(), above});
    stack.push_back({i + 1, below});
  }
  return out;
}

// True when a leaf containing point q (closed leaf boxes) references `prim`.
bool leaf_references(const detail::KdTreeArrays& a, std::uint32_t node, const double q[3], std::uint32_t prim) {
  const detail::KdNode& n = a.nodes[node];
  if (n.is_leaf()) {
    for (std::uint32_t i = n.first(); i < n.first() + n.count(); ++i)
      if (a.prim_indices[i] == prim) return true;
    return false;
  }
  const double s = n.split(), x = q[n.axis()];
  if (x <= s && leaf_references(a, node + 1, q, prim)) return true;
  return x >= s && leaf_references(a, n.above_child(), q, prim);
}

}  // namespace

TEST_CASE("kdtree: node layout round-trips") {
  const auto inner = detail::KdNode::make_inner(2, -1.5f, 12345);
  CHECK_FALSE(inner.is_leaf());
  CHECK(inner.axis() == 2);
  CHECK(inner.split() == -1.5f);
  CHECK(inner.above_child() == 12345);
  const auto leaf = detail::KdNode::make_leaf(77, detail::KdNode::max_index);
  CHECK(leaf.is_leaf());
  CHECK(leaf.first() == 77);
  CHECK(leaf.count() == detail::KdNode::max_index);
}

TEST_CASE("kdtree: clipping a triangle to a box is exact and conservative") {
  const Triangle t{{0, 0, 0}, {4, 0, 0}, {0, 4, 0}};
  Aabb box;
  box.lo = {1, 1, -1};
  box.hi = {2, 2, 1};
  Aabb c = detail::clip_triangle_to_box(t, box);
  CHECK(c.lo == Vec3{1, 1, 0});
  CHECK(c.hi == Vec3{2, 2, 0});
  box.lo = {3, 3, -1};  // beyond the hypotenuse x + y = 4
  box.hi = {5, 5, 1};
  CHECK(detail::clip_triangle_to_box(t, box).is_empty());
  box.lo = {2, 1, -1};  // only the corner region x + y <= 4 within [2,3]x[1,3]
  box.hi = {3, 3, 1};
  c = detail::clip_triangle_to_box(t, box);
  CHECK(c.lo == Vec3{2, 1, 0});
  CHECK(c.hi.x == 3.0f);
  CHECK(c.hi.y == 2.0f);
}

TEST_CASE("kdtree: every point of a triangle lies in a leaf referencing it; budget and depth hold") {
  for (const auto& [name, mesh] : test::standard_meshes(false)) {
    CAPTURE(name);
    const Scene scene = Scene::build(mesh, kd_options());
    const auto& a = kd_of(scene).arrays();
    const std::size_t n = finite_triangles(mesh);
    const SceneStats st = scene.stats();
    CHECK(st.referenced_triangles == a.prim_indices.size());
    CHECK(double(st.referenced_triangles) <= detail::kd_duplication_budget * double(n) + 1.0);
    CHECK(st.depth <= detail::kd_max_depth(n) + 1);
    CHECK(st.triangles == mesh.triangle_count());
    if (n == 0) {
      CHECK(a.nodes.empty());
      continue;
    }
    const auto leaves = leaves_of(a);
    CHECK(leaves.size() == st.leaves);
    CHECK(st.nodes + st.leaves == a.nodes.size());
    std::uint64_t hist_leaves = 0;
    for (auto c : st.leaf_size_histogram) hist_leaves += c;
    CHECK(hist_leaves == st.leaves);
    for (std::uint32_t p : a.prim_indices) {
      REQUIRE(p < mesh.triangle_count());
      CHECK(mesh.is_finite_triangle(p));
    }
    // Every point of every triangle lies in some leaf that references the triangle: checked at the corners, edge
    // midpoints and interior points with dyadic barycentrics (exact in double), walking down both children when a
    // point lies on a split plane.
    std::size_t missing = 0;
    const double weights[][3] = {{1, 0, 0}, {0, 1, 0},       {0, 0, 1},         {0.5, 0.5, 0},    {0, 0.5, 0.5},
                                 {0.5, 0, 0.5}, {0.25, 0.25, 0.5}, {0.125, 0.375, 0.5}, {0.75, 0.125, 0.125}};
    for (std::uint32_t p = 0; p < mesh.triangle_count(); ++p) {
      if (!mesh.is_finite_triangle(p)) continue;
      const Triangle t = mesh.triangle(p);
      for (const auto& w : weights) {
        double q[3];
        for (int k = 0; k < 3; ++k) q[k] = w[0] * t.v0[k] + w[1] * t.v1[k] + w[2] * t.v2[k];
        if (!leaf_references(a, 0, q, p)) ++missing;
      }
    }
    CHECK(missing == 0);
  }
}

TEST_CASE("kdtree: bitwise identical for 1 and 2 threads, and fast on degenerate input") {
  for (const auto& [name, mesh] : test::standard_meshes(true)) {
    CAPTURE(name);
    const Scene s1 = Scene::build(mesh, kd_options(1));
    const Scene s2 = Scene::build(mesh, kd_options(2));
    const auto& a1 = kd_of(s1).arrays();
    const auto& a2 = kd_of(s2).arrays();
    REQUIRE(a1.nodes.size() == a2.nodes.size());
    REQUIRE(a1.prim_indices.size() == a2.prim_indices.size());
    CHECK(std::ranges::equal(std::as_bytes(a1.nodes), std::as_bytes(a2.nodes)));  // (memcmp of empty spans is UB)
    CHECK(std::ranges::equal(std::as_bytes(a1.prim_indices), std::as_bytes(a2.prim_indices)));
    const std::size_t n = finite_triangles(mesh);
    CHECK(double(a1.prim_indices.size()) <= detail::kd_duplication_budget * double(n) + 1.0);
    const SceneStats st = s1.stats();
    CHECK(st.depth <= detail::kd_max_depth(n) + 1);
    MESSAGE(name << ": " << n << " tris, " << st.nodes << " inner, " << st.leaves << " leaves, depth " << st.depth
                 << ", refs " << st.referenced_triangles << ", sah " << st.sah_cost << ", "
                 << st.bytes_per_triangle << " B/tri, " << st.build_seconds * 1e3 << " ms");
  }
}

namespace {

Aabb query_box(const Mesh& m) {
  Aabb b = test::bounds(m);
  if (b.is_empty()) {
    b.lo = {0, 0, 0};
    b.hi = {1, 1, 1};
  }
  return b;
}

// Rays for one mesh: random, camera, degenerate, and rays whose tmin / tmax sit exactly on a hit.
std::vector<Ray> query_rays(const Scene& naive, std::uint64_t seed, std::size_t n, int camera) {
  const Aabb box = query_box(naive.mesh());
  std::vector<Ray> rays = test::random_rays(seed, n, box);
  const std::vector<Ray> cam = test::camera_rays(box, camera, camera);
  rays.insert(rays.end(), cam.begin(), cam.end());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const Vec3 c = (box.lo + box.hi) * 0.5f;
  rays.push_back({{nan, 0, 0}, {1, 0, 0}, 0, inf});
  rays.push_back({c, {0, 0, 0}, 0, inf});
  rays.push_back({c, {inf, 1, 0}, 0, inf});
  rays.push_back({c, {0, 0, 1}, 2, 1});
  rays.push_back({c, {0, 0, 1}, -inf, inf});
  rays.push_back({{c.x, c.y, box.lo.z - 1}, {0, 0, 1}, 0, inf});  // axis-parallel rays
  rays.push_back({{box.lo.x - 1, c.y, c.z}, {1, 0, 0}, 0, inf});
  const std::size_t base = rays.size();
  for (std::size_t i = 0; i < base; i += 7) {
    const Hit h = naive.intersect(rays[i]);
    if (!h.is_hit()) continue;
    Ray r = rays[i];
    r.tmax = h.t;  // a hit exactly at tmax counts
    rays.push_back(r);
    r.tmin = h.t;  // ... and exactly at tmin
    rays.push_back(r);
    r.tmax = std::nextafter(h.t, -inf);  // tmin > tmax: a miss
    rays.push_back(r);
    Ray from_surface = rays[i];  // a ray starting on the surface
    from_surface.origin = rays[i].origin + rays[i].direction * h.t;
    from_surface.tmin = 0;
    rays.push_back(from_surface);
  }
  return rays;
}

std::vector<Vec3> query_points(const Mesh& m, std::uint64_t seed, std::size_t n, std::size_t on_surface) {
  std::vector<Vec3> pts = test::random_points(seed, n, query_box(m));
  for (std::size_t i = 0; i < m.triangle_count(); i += std::max<std::size_t>(1, m.triangle_count() / std::max<std::size_t>(1, on_surface))) {
    if (!m.is_finite_triangle(i)) continue;
    const Triangle t = m.triangle(i);
    pts.push_back(t.v0);  // on a vertex
    pts.push_back((t.v0 + t.v1 + t.v2) * (1.0f / 3.0f));  // on the surface
  }
  return pts;
}

void check_same_hit(const Hit& got, const Hit& want) {
  CHECK(got.prim == want.prim);
  CHECK(std::memcmp(&got.t, &want.t, sizeof(float)) == 0);
  CHECK(std::memcmp(&got.u, &want.u, sizeof(float)) == 0);
  CHECK(std::memcmp(&got.v, &want.v, sizeof(float)) == 0);
}

void check_same_point(const ClosestPoint& got, const ClosestPoint& want) {
  CHECK(got.prim == want.prim);
  CHECK(std::memcmp(&got, &want, sizeof(ClosestPoint)) == 0);
}

struct QueryCounts {
  std::size_t rays, camera, points, on_surface;
};

std::size_t check_against_naive(const Mesh& mesh, std::uint64_t seed, QueryCounts q) {
  const Scene naive = Scene::build(mesh, BuildOptions{.structure = Structure::naive});
  const Scene kd = Scene::build(mesh, kd_options());
  const std::vector<Ray> rays = query_rays(naive, seed, q.rays, static_cast<int>(q.camera));
  std::size_t hits = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    CAPTURE(i);
    const Hit want = naive.intersect(rays[i]);
    hits += want.is_hit() ? 1 : 0;
    check_same_hit(kd.intersect(rays[i]), want);
    CHECK(kd.occluded(rays[i]) == naive.occluded(rays[i]));
  }

  // Batch queries (the default TBB loop) give the single-query answers for any thread count.
  for (int threads : {1, 2}) {
    std::vector<Hit> batch(rays.size());
    kd.intersect(rays, batch, QueryOptions{.threads = threads});
    for (std::size_t i = 0; i < rays.size(); i += 3) check_same_hit(batch[i], kd.intersect(rays[i]));
  }

  const std::vector<Vec3> pts = query_points(mesh, seed + 1, q.points, q.on_surface);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    CAPTURE(i);
    const ClosestPoint want = naive.closest_point(pts[i]);
    check_same_point(kd.closest_point(pts[i]), want);
    if (!want.is_found()) continue;
    // max_dist inclusive at exactly the distance, and "none" just below it.
    check_same_point(kd.closest_point(pts[i], want.distance), naive.closest_point(pts[i], want.distance));
    const float below = std::nextafter(want.distance, 0.0f);
    check_same_point(kd.closest_point(pts[i], below), naive.closest_point(pts[i], below));
    if (i % 4 == 0) {
      for (float r : {want.distance, want.distance * 2.0f + 1e-3f, want.distance * 10.0f})
        CHECK(kd.triangles_within(pts[i], r) == naive.triangles_within(pts[i], r));
    }
  }
  return hits;
}

}  // namespace

TEST_CASE("kdtree: ray by ray and point by point equal to the naive baseline") {
  std::uint64_t seed = 1000;
  std::size_t hits = 0;
  for (const auto& [name, mesh] : test::standard_meshes(false)) {
    CAPTURE(name);
    hits += check_against_naive(mesh, ++seed, {400, 16, 150, 40});
  }
  CHECK(hits > 2000);  // the rays exercise the trees
}

TEST_CASE("kdtree: large degenerate scenes equal the naive baseline") {
  // 100k duplicates of one triangle, and a 100k sphere: few queries (the oracle is O(N) per query).
  for (const auto& [name, mesh] : test::standard_meshes(true)) {
    if (name != "identical centroids" && name != "sphere 100k") continue;
    CAPTURE(name);
    REQUIRE(mesh.triangle_count() > 50000);
    check_against_naive(mesh, 77, {40, 6, 8, 4});
  }
}

TEST_CASE("kdtree: watertight on closed spheres (rays at every vertex and edge point), also far from the origin") {
  struct Config {
    float scale;
    Vec3 offset;
  };
  const Config configs[] = {{1e-3f, {}}, {1.0f, {}}, {1e3f, {}}, {10.0f, {1e5f, 0, 0}},
                            {100.0f, {148376.0f, 1234.0f, -223423.0f}}};
  for (const Config& cfg : configs) {
    const Mesh m = test::sphere(10, 20, cfg.scale, cfg.offset, 0.2f, 5);
    const Scene naive = Scene::build(m, {.structure = Structure::naive});
    const Scene kd = Scene::build(m, kd_options());
    const std::span<const Vec3> pos = m.positions();
    const std::span<const std::uint32_t> idx = m.indices();
    std::vector<Vec3> targets(pos.begin(), pos.end());
    for (std::size_t t = 0; t < m.triangle_count(); ++t)
      for (int k = 0; k < 3; ++k) {
        const Vec3 p = pos[idx[3 * t + k]], q = pos[idx[3 * t + (k + 1) % 3]];
        targets.push_back(p + (q - p) * 0.5f);
      }
    std::size_t misses = 0;
    for (const Vec3& o : {cfg.offset, cfg.offset + Vec3{0.3f, -0.2f, 0.1f} * cfg.scale})
      for (const Vec3& target : targets) {
        const Ray ray{o, target - o};
        if (ray.direction == Vec3{}) continue;
        const Hit h = kd.intersect(ray);
        misses += h.is_hit() ? 0 : 1;
        check_same_hit(h, naive.intersect(ray));
        CHECK(kd.occluded(ray));
      }
    CHECK_MESSAGE(misses == 0, "scale " << cfg.scale << " offset " << cfg.offset.x << ": " << misses << " misses");
  }
}

TEST_CASE("kdtree: rays lying in split planes, crossing them at vertices, and axis-parallel rays equal naive") {
  for (const Mesh& m : {test::grid(12, 9, 1.0f, {0.25f, -3.0f, 2.0f}), test::sphere(12, 24, 2.0f, {1, 2, 3}),
                        test::random_soup(9, 400)}) {
    const Scene naive = Scene::build(m, {.structure = Structure::naive});
    const Scene kd = Scene::build(m, kd_options());
    const auto& a = kd_of(kd).arrays();
    const Aabb box = query_box(m);
    test::Rng rng(5);
    std::vector<Ray> rays;
    for (std::size_t i = 0; i < a.nodes.size() && rays.size() < 3000; ++i) {
      const detail::KdNode& n = a.nodes[i];
      if (n.is_leaf()) continue;
      const int axis = n.axis();
      Vec3 o = rng.point_in(box), d = rng.direction();
      float* oc = axis == 0 ? &o.x : (axis == 1 ? &o.y : &o.z);
      float* dc = axis == 0 ? &d.x : (axis == 1 ? &d.y : &d.z);
      *oc = n.split();
      *dc = 0.0f;  // in the plane
      rays.push_back({o, d, 0, inf});
      rays.push_back({o, -d, -inf, inf});
      // Crossing the plane exactly at a mesh vertex.
      const Vec3 v = m.positions()[rng.below(m.positions().size())];
      const Vec3 from = rng.point_in(box);
      if (!(v == from)) rays.push_back({from, v - from, 0, inf});
    }
    for (int axis = 0; axis < 3; ++axis)  // axis-parallel rays through vertices
      for (std::size_t k = 0; k < 200; ++k) {
        const Vec3 v = m.positions()[rng.below(m.positions().size())];
        Vec3 d{};
        (axis == 0 ? d.x : (axis == 1 ? d.y : d.z)) = (k % 2) ? 1.0f : -1.0f;
        rays.push_back({v - d * 10.0f, d, 0, inf});
      }
    std::size_t hits = 0;
    for (const Ray& r : rays) {
      const Hit want = naive.intersect(r);
      hits += want.is_hit() ? 1 : 0;
      check_same_hit(kd.intersect(r), want);
      CHECK(kd.occluded(r) == naive.occluded(r));
    }
    CHECK(hits > rays.size() / 10);
  }
}

TEST_CASE("kdtree: extreme magnitudes (1e30 and 1e-30 scenes, rays from 3e38) equal naive") {
  std::size_t hits = 0;
  for (const Mesh& m : {test::random_soup(11, 300, 1e30f, {}, 0.3f), test::random_soup(12, 300, 1e-30f, {}, 0.3f),
                        test::random_soup(13, 300, 1.0f, {-3e38f, 0, 0}, 0.3f)}) {
    hits += check_against_naive(m, 99, {200, 8, 40, 10});
    const Scene naive = Scene::build(m, {.structure = Structure::naive});
    const Scene kd = Scene::build(m, kd_options());
    const Aabb box = query_box(m);
    test::Rng rng(3);
    for (int i = 0; i < 200; ++i) {  // from very far away towards points in the box
      const Vec3 target = rng.point_in(box);
      const Vec3 origin = rng.direction() * 3e38f;
      const Ray r{origin, target - origin, 0, inf};
      check_same_hit(kd.intersect(r), naive.intersect(r));
      CHECK(kd.occluded(r) == naive.occluded(r));
    }
  }
  CHECK(hits > 0);
}

TEST_CASE("kdtree: the split search on kept sorted events equals the per-node sort, through partitions") {
  using namespace mq::detail;
  const Mesh meshes[] = {test::random_soup(3, 300), test::grid(6, 5), test::duplicates(40), test::slivers(8, 200),
                         test::sphere(8, 12, 1.0f, {}, 0.05f), test::subdivide(test::grid(2, 2, 1e-3f, {1e5f, 0, 0}), 2)};
  const KdCosts costs{};
  for (const Mesh& mesh : meshes) {
    // Root references, then a few generations of children split at the exact winner (straddlers re-clipped).
    std::vector<KdRef> refs;
    Aabb box;
    for (std::uint32_t i = 0; i < mesh.triangle_count(); ++i) {
      const Triangle t = mesh.triangle(i);
      KdRef r;
      r.box.grow(t.v0), r.box.grow(t.v1), r.box.grow(t.v2);
      r.prim = i;
      box.grow(r.box);
      refs.push_back(r);
    }
    KdEvents events;
    make_kd_events(refs, events);
    std::vector<float> scratch;
    for (int level = 0; level < 6 && refs.size() > 1; ++level) {
      CAPTURE(level);
      CAPTURE(refs.size());
      for (std::uint64_t budget : {std::uint64_t(-1), std::uint64_t(refs.size() + refs.size() / 8)}) {
        const KdSplit want = find_kd_split_exact(box, refs, costs, budget, scratch);
        const KdSplit got = find_kd_split_sorted(box, refs.size(), events, costs, budget);
        REQUIRE(got.axis == want.axis);
        if (want.axis < 0) continue;
        CHECK(got.split == want.split);
        CHECK(got.cost == want.cost);
        CHECK(got.below == want.below);
        CHECK(got.above == want.above);
      }
      const KdSplit split = find_kd_split_exact(box, refs, costs, std::uint64_t(-1), scratch);
      if (split.axis < 0) break;
      // Follow the larger child, as the builder partitions (clipped boxes for references on both sides).
      Aabb below_box = box, above_box = box;
      float* below_hi[3] = {&below_box.hi.x, &below_box.hi.y, &below_box.hi.z};
      float* above_lo[3] = {&above_box.lo.x, &above_box.lo.y, &above_box.lo.z};
      *below_hi[split.axis] = *above_lo[split.axis] = split.split;
      KdSides sides;
      std::vector<KdRef> below, above;
      for (const KdRef& r : refs) {
        const bool b = kd_goes_below(r.box, split.axis, split.split), a = kd_goes_above(r.box, split.axis, split.split);
        sides.side.push_back(b && a ? 2 : b ? 0 : 1);
        sides.below_index.push_back(static_cast<std::uint32_t>(below.size()));
        sides.above_index.push_back(static_cast<std::uint32_t>(above.size()));
        if (b && a) {
          const Triangle t = mesh.triangle(r.prim);
          Aabb cb = clip_triangle_to_box(t, below_box), ca = clip_triangle_to_box(t, above_box);
          if (cb.is_empty()) cb = below_box;
          if (ca.is_empty()) ca = above_box;
          below.push_back({cb, r.prim});
          above.push_back({ca, r.prim});
        } else {
          (b ? below : above).push_back(r);
        }
      }
      KdEvents eb, ea;
      split_kd_events(events, sides, below, above, eb, ea);
      // The children's lists hold exactly the events of their references, sorted by (position, type).
      for (auto [child, ev] : {std::pair{&below, &eb}, std::pair{&above, &ea}}) {
        KdEvents fresh;
        make_kd_events(*child, fresh);
        for (int axis = 0; axis < 3; ++axis) {
          std::vector<KdEvent> got = ev->axis[axis];
          CHECK(std::is_sorted(got.begin(), got.end(), [](KdEvent x, KdEvent y) { return (x >> 30) < (y >> 30); }));
          std::sort(got.begin(), got.end());
          CHECK(got == fresh.axis[axis]);
        }
      }
      const bool go_below = below.size() >= above.size();
      refs = go_below ? below : above;
      box = go_below ? below_box : above_box;
      events = go_below ? eb : ea;
    }
  }
}
