#pragma once
// Embree's BVH builder feeding meshquery's traversal: the tree-quality half of issue 3's "equal or better trace
// speed on the result". Embree's own binned-SAH builder (rtcBuildBVH, RTC_BUILD_QUALITY_MEDIUM, 8 children per
// node, leaves costed in blocks of 8 as meshquery's are) builds a tree over the same triangles; it is copied into
// meshquery's BVH8 layout and traced with meshquery's kernels, so the ray cases on it against the same cases on
// meshquery's own tree compare the two builders' trees with everything else equal. Compiled only with Embree.
#include <optional>
#include <string>

#include "meshquery/scene.hpp"

namespace mqb {

/// The BVH8 scene of `mesh` whose tree Embree's builder made, after a full-validation round trip through a tree
/// file image (so the copy is proved a valid tree: child references, leaf ranges, prim ids, every box containing
/// its triangles). Throws std::runtime_error when Embree fails or the copy does not validate.
mq::Scene embree_tree_scene(const mq::Mesh& mesh);

}  // namespace mqb
