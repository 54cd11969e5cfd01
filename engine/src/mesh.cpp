#include "meshquery/mesh.hpp"

#include <algorithm>
#include <limits>
#include <string>

namespace mq {
namespace {

void validate_indices(std::span<const Vec3> positions, std::span<const std::uint32_t> indices) {
  if (indices.size() % 3 != 0)
    throw Error("mesh: index count " + std::to_string(indices.size()) + " is not a multiple of 3");
  if (indices.size() / 3 > std::numeric_limits<std::uint32_t>::max() - 1)
    throw Error("mesh: " + std::to_string(indices.size() / 3) +
                " triangles exceed the 2^32-1 limit of 32-bit primitive ids");
  if (positions.size() > std::numeric_limits<std::uint32_t>::max())
    throw Error("mesh: " + std::to_string(positions.size()) + " vertices exceed the 32-bit index range");
  // A branch-free (vectorisable) maximum first; the loop that names the bad index runs only when one exists.
  std::uint32_t max_index = 0;
  for (const std::uint32_t i : indices) max_index = std::max(max_index, i);
  if (indices.empty() || max_index < positions.size()) return;
  for (std::size_t i = 0; i < indices.size(); ++i) {
    if (indices[i] >= positions.size())
      throw Error("mesh: triangle " + std::to_string(i / 3) + " corner " + std::to_string(i % 3) + " has index " +
                  std::to_string(indices[i]) + ", but there are only " + std::to_string(positions.size()) +
                  " vertices");
  }
}

struct OwnedStorage {
  std::vector<Vec3> positions;
  std::vector<std::uint32_t> indices;
};

}  // namespace

Mesh::Mesh() = default;

Mesh Mesh::from_indexed(std::span<const Vec3> positions, std::span<const std::uint32_t> indices) {
  validate_indices(positions, indices);
  auto storage = std::make_shared<OwnedStorage>();
  storage->positions.assign(positions.begin(), positions.end());
  storage->indices.assign(indices.begin(), indices.end());
  Mesh m;
  m.positions_ = storage->positions;
  m.indices_ = storage->indices;
  m.owner_ = std::move(storage);
  return m;
}

Mesh Mesh::from_soup(std::span<const Vec3> corners) {
  if (corners.size() % 3 != 0)
    throw Error("mesh: triangle soup has " + std::to_string(corners.size()) + " corners, not a multiple of 3");
  if (corners.size() > std::numeric_limits<std::uint32_t>::max())
    throw Error("mesh: " + std::to_string(corners.size()) + " soup corners exceed the 32-bit index range");
  auto storage = std::make_shared<OwnedStorage>();
  storage->positions.assign(corners.begin(), corners.end());
  storage->indices.resize(corners.size());
  for (std::size_t i = 0; i < corners.size(); ++i) storage->indices[i] = static_cast<std::uint32_t>(i);
  Mesh m;
  m.positions_ = storage->positions;
  m.indices_ = storage->indices;
  m.owner_ = std::move(storage);
  return m;
}

Mesh Mesh::borrow(std::shared_ptr<const void> owner, std::span<const Vec3> positions,
                  std::span<const std::uint32_t> indices) {
  validate_indices(positions, indices);
  Mesh m;
  m.owner_ = std::move(owner);
  m.positions_ = positions;
  m.indices_ = indices;
  return m;
}

bool Mesh::is_finite_triangle(std::size_t prim) const {
  Triangle t = triangle(prim);
  return is_usable(t.v0) && is_usable(t.v1) && is_usable(t.v2);
}

}  // namespace mq
