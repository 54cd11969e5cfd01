#pragma once
// CGAL's AABB_tree (Epick kernel, triangle primitives) as the closest-point reference. Only ref_cgal.cpp sees CGAL
// (compiled when find_package(CGAL) succeeds: MQB_HAVE_CGAL).
#include <memory>
#include <span>

#include "bench_mesh.hpp"
#include "meshquery/types.hpp"

namespace mqb {

class CgalRef {
 public:
  /// Builds the AABB tree and its distance-query accelerator (accelerate_distance_queries).
  explicit CgalRef(const BenchMesh& mesh);
  ~CgalRef();
  CgalRef(const CgalRef&) = delete;
  CgalRef& operator=(const CgalRef&) = delete;

  /// closest_point_and_primitive for each point, one thread. Fills point, distance, prim.
  void closest_points(std::span<const mq::Vec3> points, std::span<mq::ClosestPoint> out) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mqb
