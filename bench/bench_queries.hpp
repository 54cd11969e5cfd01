#pragma once
// The query sets every case runs on both sides: camera rays (in 4x4 tiles so consecutive rays form coherent
// packets of 8 and 16), incoherent random rays, shadow rays, and query points. All deterministic.
#include <cstdint>
#include <vector>

#include "bench_mesh.hpp"
#include "meshquery/types.hpp"

namespace mqb {

/// Pinhole camera rays, `size` x `size` (size a multiple of 4), looking at the mesh's box from a fixed diagonal
/// direction so the mesh fills the view. Ordered tile by tile (4x4 tiles, rows inside a tile), so rays [16k,
/// 16k+16) are one tile and [8k, 8k+8) a 4x2 half-tile.
std::vector<mq::Ray> camera_rays(const BenchMesh& mesh, int size);

/// `count` rays with origins uniform in the mesh's box and directions uniform on the sphere, tmax = inf.
std::vector<mq::Ray> random_rays(const BenchMesh& mesh, std::size_t count, std::uint32_t seed);

/// `count` shadow rays: from random points on random triangles, lifted off the surface by 1e-4 of the box
/// diagonal along the face normal towards the light, to a point light above the box; tmax = 1 (the light).
std::vector<mq::Ray> shadow_rays(const BenchMesh& mesh, std::size_t count, std::uint32_t seed);

/// `count` points uniform in the mesh's box grown by 10% on each side.
std::vector<mq::Vec3> random_points(const BenchMesh& mesh, std::size_t count, std::uint32_t seed);

}  // namespace mqb
