#include "meshquery/scene.hpp"

#include <algorithm>
#include <chrono>
#include <new>
#include <string>

#include "scene_impl.hpp"

namespace mq {

const char* to_string(Structure s) {
  switch (s) {
    case Structure::naive: return "naive";
    case Structure::bbox: return "bbox";
    case Structure::bvh: return "bvh";
    case Structure::kdtree: return "kdtree";
  }
  return "unknown";
}

Structure parse_structure(const std::string& name) {
  for (Structure s : {Structure::naive, Structure::bbox, Structure::bvh, Structure::kdtree})
    if (name == to_string(s)) return s;
  throw Error("unknown structure '" + name + "' (expected bvh, kdtree, naive or bbox)");
}

const char* to_string(Kernel k) {
  switch (k) {
    case Kernel::automatic: return "auto";
    case Kernel::single: return "single";
    case Kernel::packet8: return "packet8";
    case Kernel::packet16: return "packet16";
  }
  return "unknown";
}

Kernel parse_kernel(const std::string& name) {
  for (Kernel k : {Kernel::automatic, Kernel::single, Kernel::packet8, Kernel::packet16})
    if (name == to_string(k)) return k;
  throw Error("unknown kernel '" + name + "' (expected auto, single, packet8 or packet16)");
}

const char* to_string(BuildQuality q) {
  switch (q) {
    case BuildQuality::standard: return "standard";
    case BuildQuality::fast: return "fast";
  }
  return "unknown";
}

BuildQuality parse_build_quality(const std::string& name) {
  for (BuildQuality q : {BuildQuality::standard, BuildQuality::fast})
    if (name == to_string(q)) return q;
  throw Error("unknown build quality '" + name + "' (expected standard or fast)");
}

void BuildOptions::validate() const {
  if (structure == Structure::bvh && width != 4 && width != 8)
    throw Error("build: width must be 4 or 8, got " + std::to_string(width));
  if (max_leaf_size < 1 || max_leaf_size > 64)
    throw Error("build: max_leaf_size must be in 1..64, got " + std::to_string(max_leaf_size));
  if (bins < 2 || bins > 32) throw Error("build: bins must be in 2..32, got " + std::to_string(bins));
  if (quality != BuildQuality::standard && quality != BuildQuality::fast)
    throw Error("build: unknown quality " + std::to_string(static_cast<int>(quality)));
  if (threads < 0) throw Error("build: threads must be >= 0 (0 = all), got " + std::to_string(threads));
  if (!(traversal_cost > 0.0f) || !(intersection_cost > 0.0f) || traversal_cost == inf || intersection_cost == inf)
    throw Error("build: traversal_cost and intersection_cost must be positive and finite");
}

Scene::Scene() : Scene(detail::make_naive_scene(Mesh{}, BuildOptions{.structure = Structure::naive})) {}

Scene::Scene(std::shared_ptr<const detail::SceneImpl> impl) : impl_(std::move(impl)) {}

Scene Scene::build(Mesh mesh, const BuildOptions& options) {
  options.validate();
  try {
    return build_unchecked(std::move(mesh), options);
  } catch (const std::bad_alloc&) {
    // Every builder releases what it allocated by RAII; only the error type changes here.
    throw Error(std::string("build: out of memory while building the ") + to_string(options.structure));
  }
}

Scene Scene::build_unchecked(Mesh mesh, const BuildOptions& options) {
  switch (options.structure) {
    case Structure::naive: return Scene(detail::make_naive_scene(std::move(mesh), options));
    case Structure::bbox: return Scene(detail::make_bbox_scene(std::move(mesh), options));
    case Structure::bvh: return Scene(detail::make_bvh_scene(std::move(mesh), options));
    case Structure::kdtree: return Scene(detail::make_kdtree_scene(std::move(mesh), options));
  }
  throw Error("build: unknown structure");
}

const Mesh& Scene::mesh() const { return impl_->mesh(); }
Structure Scene::structure() const { return impl_->structure(); }
int Scene::width() const { return impl_->width(); }
SceneStats Scene::stats() const { return impl_->stats(); }

Hit Scene::intersect(const Ray& ray) const { return impl_->intersect(ray); }
bool Scene::occluded(const Ray& ray) const { return impl_->occluded(ray); }

void Scene::intersect(std::span<const Ray> rays, std::span<Hit> hits, const QueryOptions& options) const {
  if (hits.size() != rays.size())
    throw Error("intersect: " + std::to_string(rays.size()) + " rays but room for " + std::to_string(hits.size()) +
                " hits");
  impl_->intersect(rays, hits, options);
}

void Scene::occluded(std::span<const Ray> rays, std::span<std::uint8_t> out, const QueryOptions& options) const {
  if (out.size() != rays.size())
    throw Error("occluded: " + std::to_string(rays.size()) + " rays but room for " + std::to_string(out.size()) +
                " results");
  impl_->occluded(rays, out, options);
}

ClosestPoint Scene::closest_point(Vec3 p, float max_dist) const {
  if (!is_finite(p) || !(max_dist >= 0.0f)) return {};  // NaN/inf point, negative or NaN radius: nothing found
  return impl_->closest_point(p, max_dist);
}

void Scene::closest_points(std::span<const Vec3> points, std::span<ClosestPoint> out, float max_dist,
                           const QueryOptions& options) const {
  if (out.size() != points.size())
    throw Error("closest_points: " + std::to_string(points.size()) + " points but room for " +
                std::to_string(out.size()) + " results");
  if (!(max_dist >= 0.0f)) {
    std::fill(out.begin(), out.end(), ClosestPoint{});
    return;
  }
  impl_->closest_points(points, out, max_dist, options);  // implementations skip non-finite points themselves
}

std::vector<std::uint32_t> Scene::triangles_within(Vec3 p, float radius) const {
  std::vector<std::uint32_t> out;
  impl_->triangles_within(p, radius, out);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace mq
