#include "ref_cgal.hpp"

#include <cmath>
#include <vector>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

namespace mqb {
namespace {
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Triangles = std::vector<K::Triangle_3>;
using Primitive = CGAL::AABB_triangle_primitive<K, Triangles::const_iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;
}  // namespace

struct CgalRef::Impl {
  Triangles triangles;
  Tree tree;
};

CgalRef::CgalRef(const BenchMesh& mesh) : impl_(std::make_unique<Impl>()) {
  auto pt = [&](std::uint32_t i) {
    const mq::Vec3 p = mesh.positions[i];
    return K::Point_3(p.x, p.y, p.z);
  };
  impl_->triangles.reserve(mesh.triangle_count());
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t)
    impl_->triangles.emplace_back(pt(mesh.indices[3 * t]), pt(mesh.indices[3 * t + 1]), pt(mesh.indices[3 * t + 2]));
  impl_->tree.insert(impl_->triangles.cbegin(), impl_->triangles.cend());
  impl_->tree.build();
  impl_->tree.accelerate_distance_queries();
}

CgalRef::~CgalRef() = default;

void CgalRef::closest_points(std::span<const mq::Vec3> points, std::span<mq::ClosestPoint> out) const {
  const auto begin = impl_->triangles.cbegin();
  for (std::size_t i = 0; i < points.size(); ++i) {
    const K::Point_3 p(points[i].x, points[i].y, points[i].z);
    const auto [q, prim] = impl_->tree.closest_point_and_primitive(p);
    mq::ClosestPoint& r = out[i];
    r = mq::ClosestPoint{};
    r.point = {static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())};
    r.distance = static_cast<float>(std::sqrt(CGAL::to_double(CGAL::squared_distance(p, q))));
    r.prim = static_cast<std::uint32_t>(prim - begin);
  }
}

}  // namespace mqb
