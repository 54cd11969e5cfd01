#pragma once
// FCL (BVHModel<OBBRSS>, double) as the mesh-mesh reference. Only ref_fcl.cpp sees FCL and Eigen (compiled when
// pkg-config finds fcl: MQB_HAVE_FCL).
#include <memory>
#include <vector>

#include "bench_mesh.hpp"
#include "meshquery/types.hpp"

namespace mqb {

class FclRef {
 public:
  /// Builds the OBBRSS BVH of `mesh`.
  explicit FclRef(const BenchMesh& mesh);
  ~FclRef();
  FclRef(const FclRef&) = delete;
  FclRef& operator=(const FclRef&) = delete;

  /// fcl::collide with all contacts (num_max_contacts unlimited, pairs only: enable_contact = false), `b` placed
  /// by `b_to_a` (rigid). Returns the pairs sorted by (a, b).
  static std::vector<mq::PrimPair> collide(const FclRef& a, const FclRef& b, const mq::Transform& b_to_a);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mqb
