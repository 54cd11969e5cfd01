#include "ref_fcl.hpp"

#include <algorithm>
#include <limits>

#include <fcl/fcl.h>

namespace mqb {

struct FclRef::Impl {
  std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>> model;
};

FclRef::FclRef(const BenchMesh& mesh) : impl_(std::make_unique<Impl>()) {
  std::vector<fcl::Vector3d> vertices;
  vertices.reserve(mesh.positions.size());
  for (const mq::Vec3& p : mesh.positions) vertices.emplace_back(p.x, p.y, p.z);
  std::vector<fcl::Triangle> triangles;
  triangles.reserve(mesh.triangle_count());
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t)
    triangles.emplace_back(mesh.indices[3 * t], mesh.indices[3 * t + 1], mesh.indices[3 * t + 2]);
  impl_->model = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
  impl_->model->beginModel(static_cast<int>(triangles.size()), static_cast<int>(vertices.size()));
  impl_->model->addSubModel(vertices, triangles);
  impl_->model->endModel();
}

FclRef::~FclRef() = default;

std::vector<mq::PrimPair> FclRef::collide(const FclRef& a, const FclRef& b, const mq::Transform& b_to_a) {
  fcl::Transform3d tb = fcl::Transform3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) tb.linear()(r, c) = b_to_a.m[r][c];
    tb.translation()(r) = b_to_a.m[r][3];
  }
  fcl::CollisionObjectd oa(a.impl_->model, fcl::Transform3d::Identity());
  fcl::CollisionObjectd ob(b.impl_->model, tb);
  fcl::CollisionRequestd request(std::numeric_limits<std::size_t>::max(), false);
  fcl::CollisionResultd result;
  fcl::collide(&oa, &ob, request, result);
  std::vector<fcl::Contactd> contacts;
  result.getContacts(contacts);
  std::vector<mq::PrimPair> pairs;
  pairs.reserve(contacts.size());
  for (const auto& c : contacts)
    pairs.push_back({static_cast<std::uint32_t>(c.b1), static_cast<std::uint32_t>(c.b2)});
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

}  // namespace mqb
