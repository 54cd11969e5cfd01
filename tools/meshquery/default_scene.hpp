#pragma once
// The render demo's embedded scene, generated in code: spheres and tori resting on a tessellated ground plane.
#include <meshquery/mesh.hpp>

namespace mqcli {

/// About 75k triangles, y up, ground plane at y = 0, roughly 12 x 5 x 12 units.
mq::Mesh default_scene();

}  // namespace mqcli
