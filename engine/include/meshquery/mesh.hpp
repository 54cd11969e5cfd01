#pragma once
/// \file mesh.hpp
/// An immutable triangle mesh: float32 vertex positions and uint32 index triples. Primitive id == triangle index
/// in input order, everywhere in meshquery.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "meshquery/types.hpp"

namespace mq {

/// The three corners of one triangle.
struct Triangle {
  Vec3 v0, v1, v2;
};

/// An immutable indexed triangle mesh. Copies are cheap (shared, read-only storage). The storage is either owned
/// (built from the caller's data, which is copied) or borrowed from a memory-mapped tree file that the mesh keeps
/// alive.
class Mesh {
 public:
  /// An empty mesh (0 triangles).
  Mesh();

  /// Copies `positions` and `indices` (3 per triangle). Throws mq::Error when indices.size() is not a multiple of
  /// 3, when an index is out of range (naming the triangle), or when there are more than 2^32-1 triangles or
  /// vertices. Triangles with NaN/inf or huge (> max_coordinate) vertices keep their ids but never hit anything.
  static Mesh from_indexed(std::span<const Vec3> positions, std::span<const std::uint32_t> indices);

  /// A triangle soup: 3 consecutive positions per triangle. Throws mq::Error when the count is not a multiple of 3.
  static Mesh from_soup(std::span<const Vec3> corners);

  /// Wraps storage owned by `owner` (e.g. a memory-mapped file) without copying; validates the indices like
  /// from_indexed. `owner` is kept alive as long as any copy of the mesh.
  static Mesh borrow(std::shared_ptr<const void> owner, std::span<const Vec3> positions,
                     std::span<const std::uint32_t> indices);

  std::size_t triangle_count() const { return indices_.size() / 3; }
  std::size_t vertex_count() const { return positions_.size(); }
  bool empty() const { return indices_.empty(); }
  std::span<const Vec3> positions() const { return positions_; }
  /// 3 indices per triangle.
  std::span<const std::uint32_t> indices() const { return indices_; }
  /// The corners of triangle `prim`. Precondition: prim < triangle_count().
  Triangle triangle(std::size_t prim) const {
    return {positions_[indices_[3 * prim]], positions_[indices_[3 * prim + 1]], positions_[indices_[3 * prim + 2]]};
  }
  /// True when all three corners of triangle `prim` are usable (finite, |coordinate| <= max_coordinate): the
  /// triangles every structure answers queries with. The others keep their ids but are skipped.
  bool is_finite_triangle(std::size_t prim) const;

 private:
  std::shared_ptr<const void> owner_;
  std::span<const Vec3> positions_;
  std::span<const std::uint32_t> indices_;
};

}  // namespace mq
