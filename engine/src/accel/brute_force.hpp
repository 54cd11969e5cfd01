#pragma once
// Brute-force queries over a list of triangle ids: the loops behind the naive and bbox scenes, and the oracle every
// accelerated structure is tested against. Policies (the accelerated structures must match them):
//   intersect:        smallest t; among equal t the lowest prim id.
//   closest_point:    smallest distance (compared in double); among equal distances the lowest prim id; found only
//                     when the float distance <= max_dist.
//   triangles_within: every listed triangle whose float distance (closest_point_on_triangle) is <= radius.
#include <cstdint>
#include <span>
#include <vector>

#include "meshquery/build.hpp"
#include "meshquery/mesh.hpp"
#include "meshquery/types.hpp"

namespace mq::detail {

/// Ids of the triangles with all corners finite, ascending.
std::vector<std::uint32_t> finite_triangles(const Mesh& mesh);

/// Stats of a structure that is a list of `prim_count` triangle ids over `mesh` (naive, bbox) plus `extra_bytes`
/// of its own: no nodes, bytes = the ids + extra_bytes.
SceneStats prim_list_stats(Structure structure, const Mesh& mesh, std::size_t prim_count, std::size_t extra_bytes,
                           double build_seconds);

Hit brute_force_intersect(const Mesh& mesh, std::span<const std::uint32_t> prims, const Ray& ray);
bool brute_force_occluded(const Mesh& mesh, std::span<const std::uint32_t> prims, const Ray& ray);
ClosestPoint brute_force_closest_point(const Mesh& mesh, std::span<const std::uint32_t> prims, Vec3 p,
                                       float max_dist);
void brute_force_triangles_within(const Mesh& mesh, std::span<const std::uint32_t> prims, Vec3 p, float radius,
                                  std::vector<std::uint32_t>& out);

}  // namespace mq::detail
