#pragma once
/// \file geometry.hpp
/// Exact float32 geometry primitives: closest points, ray intersections and intersection tests.
/// (Filled in by the geometry work of the foundation issue.)
#include "meshquery/types.hpp"

namespace mq {}  // namespace mq
