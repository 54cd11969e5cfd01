#pragma once
// Build input: one 32-byte reference (box + triangle id) per usable triangle, partitioned in place by the builder.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "build/build_box.hpp"
#include "build/large_allocator.hpp"
#include "meshquery/mesh.hpp"

namespace mq::detail {

/// A triangle with a NaN/inf corner is unusable: it keeps its id in the mesh but is left out of the tree, so it
/// never hits and never enlarges a box (the same rule as Mesh::is_finite_triangle and the naive baseline). Every
/// finite coordinate, up to +-FLT_MAX, is built correctly: centroids are halved before adding, and extents and
/// areas that could overflow float are computed in double.
/// This is the rule's scalar definition: the builder's SIMD reference pass (refs_of_chunk in prim_refs.cpp) applies
/// the same test four coordinates at a time, and tests/test_bvh_prim_refs.cpp checks the two agree.
inline bool is_buildable(const Triangle& t) {
  const float m = max_coordinate;
  const float c[9] = {t.v0.x, t.v0.y, t.v0.z, t.v1.x, t.v1.y, t.v1.z, t.v2.x, t.v2.y, t.v2.z};
  unsigned finite = 0;
  for (float x : c) finite += unsigned(std::fabs(x) <= m);
  return finite == 9;
}

/// A triangle's box with its id stored in the bits of lo[3] (Embree's PrimRef trick: one array to partition).
/// Only min/max ever touch lane 3, never arithmetic, so the id bits cannot cause denormal slow paths.
struct PrimRef {
  BuildBox box;
  std::uint32_t id() const {
    std::uint32_t v;
    std::memcpy(&v, &box.lo[3], 4);
    return v;
  }
  void set_id(std::uint32_t v) { std::memcpy(&box.lo[3], &v, 4); }
  /// The centroid on `axis` (0..2); never overflows.
  float centroid(int axis) const { return 0.5f * box.lo[axis] + 0.5f * box.hi[axis]; }
};
static_assert(sizeof(PrimRef) == 32);

/// The references of the usable triangles in ascending id order, with the union of their boxes and of their
/// centroids (lane 3 of both is meaningless).
struct PrimRefs {
  LargeVector<PrimRef> refs;
  BuildBox bounds;
  BuildBox centroid_bounds;
};

/// Computes PrimRefs for `mesh`, in parallel (call inside with_threads). Deterministic for any thread count.
PrimRefs compute_prim_refs(const Mesh& mesh);

}  // namespace mq::detail
