#pragma once
// Leaf coverage of a KD-tree read from a tree file: the property KD traversal needs to answer like a fresh build.
#include <string>

#include "kdtree/kdtree_scene.hpp"

namespace mq::detail {

/// Throws mq::Error ("<name>: invalid KD-tree: ...") unless every leaf lists every finite triangle that can
/// overlap its cell. KD traversal visits only the cells a ray or query ball passes through and looks only at their
/// leaf lists, so a triangle missing from one cell it crosses would be missed there. The check replays the
/// builder's partition (kd_goes_below / kd_goes_above on conservatively clipped boxes, clip_triangle_to_box) down
/// the stored splits, starting from each finite triangle's box in the stored root box, and requires each triangle
/// that reaches a leaf to be listed by it (extra entries are allowed: they cost time, not answers).
/// Preconditions: `arrays` passed KdTreeScene's structural checks (ranges, ids, depth) for `mesh`, and the root
/// box contains every finite triangle.
void validate_kdtree_coverage(const Mesh& mesh, const KdTreeArrays& arrays, const std::string& name);

}  // namespace mq::detail
