#pragma once
/// \file meshquery.hpp
/// Umbrella header: everything a program embedding meshquery needs.
#include "meshquery/build.hpp"
#include "meshquery/geometry.hpp"
#include "meshquery/io.hpp"
#include "meshquery/mesh.hpp"
#include "meshquery/scene.hpp"
#include "meshquery/types.hpp"
