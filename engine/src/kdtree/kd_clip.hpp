#pragma once
// Exact per-node triangle bounds for the KD-tree builder: the triangle polygon clipped against a box.
#include "meshquery/mesh.hpp"

namespace mq::detail {

/// The bounding box of (triangle t) intersected with (box), computed by Sutherland-Hodgman polygon clipping
/// (Sutherland, Hodgman 1974, "Reentrant polygon clipping") in double precision and rounded outward to float, then
/// clamped to `box`: conservative (never smaller than the exact set) and never larger than `box`. Returns an empty
/// box when the triangle misses the box. Precondition: t has finite corners, box is not empty.
Aabb clip_triangle_to_box(const Triangle& t, const Aabb& box);

}  // namespace mq::detail
