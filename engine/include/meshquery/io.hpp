#pragma once
/// \file io.hpp
/// Tree files (prebuilt scenes) and mesh import. (Filled in by the CLI / tree-file issue.)
#include "meshquery/scene.hpp"

namespace mq {}  // namespace mq
