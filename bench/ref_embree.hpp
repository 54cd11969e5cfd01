#pragma once
// Embree 3 as a reference, behind a small interface so only ref_embree.cpp sees Embree's headers. Compiled only
// when find_package(embree 3) succeeds (MQB_HAVE_EMBREE).
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "bench_mesh.hpp"
#include "meshquery/types.hpp"

namespace mqb {

enum class EmbreeQuality { low, medium, high };

/// One Embree scene holding one triangle geometry (the bench mesh, same prim ids).
/// Makes (once per mesh, kept for the run) the padded vertex and index arrays every EmbreeRef of `mesh` shares with
/// Embree (rtcSetSharedGeometryBuffer). Call before timing a build: the builds then include no copy of the mesh.
void prepare_embree_buffers(const BenchMesh& mesh);

class EmbreeRef {
 public:
  /// Builds with the given quality and RTC_SCENE_FLAG_ROBUST or default flags, on `threads` threads (a TBB arena:
  /// Embree's "threads=N" device setting would cap the whole process through tbb::global_control).
  EmbreeRef(const BenchMesh& mesh, EmbreeQuality quality, bool robust, int threads);
  ~EmbreeRef();
  EmbreeRef(const EmbreeRef&) = delete;
  EmbreeRef& operator=(const EmbreeRef&) = delete;

  /// Bytes Embree allocated while committing (device memory monitor): the BVH and its triangle copies, without
  /// the vertex and index buffers.
  std::uint64_t bytes() const { return bytes_; }

  /// Closest hits with rtcIntersect1 / rtcIntersect8 / rtcIntersect16 (packets are consecutive rays; the last
  /// one may be partial, masked by the valid array). `coherent` sets the context's coherent flag.
  void intersect1(std::span<const mq::Ray> rays, std::span<mq::Hit> hits, int threads, bool coherent) const;
  void intersect8(std::span<const mq::Ray> rays, std::span<mq::Hit> hits, int threads, bool coherent) const;
  void intersect16(std::span<const mq::Ray> rays, std::span<mq::Hit> hits, int threads, bool coherent) const;
  /// Any hit with rtcOccluded1: 1 = occluded.
  void occluded1(std::span<const mq::Ray> rays, std::span<std::uint8_t> out, int threads) const;
  /// Closest points with rtcPointQuery and a closest-point-on-triangle callback that shrinks the query radius
  /// (the method of Embree's closest_point tutorial). Fills point, distance, prim (u, v left 0).
  void closest_points(std::span<const mq::Vec3> points, std::span<mq::ClosestPoint> out, int threads) const;

  /// "Embree 3.13.5, native packet support 4/8/16: ..." for the bench context.
  static std::string describe();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::uint64_t bytes_ = 0;
};

}  // namespace mqb
