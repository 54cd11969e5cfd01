#pragma once
// The list of every structure (and BVH width) a cross-structure test runs over.
#include <string>
#include <vector>

#include "meshquery/meshquery.hpp"

namespace mq::test {

struct StructureConfig {
  std::string name;  ///< e.g. "bvh8"
  BuildOptions options;
};

/// naive, bbox, bvh4, bvh8, kdtree (default builds).
inline std::vector<StructureConfig> all_structures() {
  std::vector<StructureConfig> out;
  out.push_back({"naive", BuildOptions{.structure = Structure::naive}});
  out.push_back({"bbox", BuildOptions{.structure = Structure::bbox}});
  out.push_back({"bvh4", BuildOptions{.structure = Structure::bvh, .width = 4}});
  out.push_back({"bvh8", BuildOptions{.structure = Structure::bvh, .width = 8}});
  out.push_back({"kdtree", BuildOptions{.structure = Structure::kdtree}});
  return out;
}

/// all_structures() plus the BVHs of fast (Morton-order) builds: for the tests that check answers against the
/// naive baseline (the other cross-structure tests exercise the query kernels, the same for either build).
inline std::vector<StructureConfig> all_structures_and_fast_builds() {
  std::vector<StructureConfig> out = all_structures();
  out.push_back({"bvh4 fast", BuildOptions{.structure = Structure::bvh, .width = 4, .quality = BuildQuality::fast}});
  out.push_back({"bvh8 fast", BuildOptions{.structure = Structure::bvh, .width = 8, .quality = BuildQuality::fast}});
  return out;
}

}  // namespace mq::test
