#pragma once
// The 13M-triangle memory target measured the way a user meets it: a fresh process holding only the mesh builds the
// tree, and its peak resident memory (VmHWM) is the answer. Inside the bench process the peak would also count
// whatever earlier cases left resident (Embree's scenes, freed memory kept by the allocators of worker threads), which
// grows with the case order, not with the build.
#include <cstdint>
#include <string>

namespace mqb {

struct BuildPeak {
  bool ok = false;
  std::string error;              ///< why the probe failed (when !ok)
  std::uint64_t peak_bytes = 0;   ///< the probe process's VmHWM: mesh (generated, then copied by the engine) + build
  std::uint64_t mesh_bytes = 0;   ///< its VmRSS just before the build started
  std::uint64_t tree_bytes = 0;   ///< SceneStats::bytes of the tree it built
};

/// Runs this executable again as `--mq_build_peak=scene,width,threads` and reads its report.
BuildPeak measure_build_peak(const std::string& scene, int width, int threads);

/// The probe side: builds `spec` ("scene,width,threads") and prints its report on stdout; returns the exit code.
int run_build_peak_probe(const std::string& spec);

}  // namespace mqb
