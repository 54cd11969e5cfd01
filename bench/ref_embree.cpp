#include "ref_embree.hpp"

#include <atomic>
#include <map>
#include <mutex>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include <embree3/rtcore.h>

#include "bench_geometry.hpp"
#include "bench_parallel.hpp"

namespace mqb {
namespace {

std::atomic<std::int64_t> g_embree_bytes{0};

bool count_memory(void*, ssize_t bytes, bool) {
  g_embree_bytes += bytes;
  return true;
}

// One default-configured device for the whole run (see EmbreeRef's constructor for why no "threads=N").
RTCDevice device() {
  static RTCDevice d = [] {
    RTCDevice dev = rtcNewDevice(nullptr);
    if (!dev) throw std::runtime_error("Embree: rtcNewDevice failed");
    rtcSetDeviceMemoryMonitorFunction(dev, count_memory, nullptr);
    return dev;
  }();
  return d;
}

void to_embree(const mq::Ray& r, RTCRayHit& rh) {
  rh.ray.org_x = r.origin.x, rh.ray.org_y = r.origin.y, rh.ray.org_z = r.origin.z;
  rh.ray.dir_x = r.direction.x, rh.ray.dir_y = r.direction.y, rh.ray.dir_z = r.direction.z;
  rh.ray.tnear = r.tmin, rh.ray.tfar = r.tmax, rh.ray.time = 0.0f;
  rh.ray.mask = 0xFFFFFFFFu, rh.ray.id = 0, rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID, rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
}

mq::Hit from_embree(const RTCRayHit& rh) {
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return {};
  return {rh.ray.tfar, rh.hit.primID, rh.hit.u, rh.hit.v};
}

// Fills SoA packet lanes [0, count) from rays[0..count) and masks the rest off.
template <class Packet, int N>
void load_packet(const mq::Ray* rays, int count, Packet& p, int* valid) {
  for (int i = 0; i < N; ++i) {
    const mq::Ray& r = rays[i < count ? i : 0];
    valid[i] = i < count ? -1 : 0;
    p.ray.org_x[i] = r.origin.x, p.ray.org_y[i] = r.origin.y, p.ray.org_z[i] = r.origin.z;
    p.ray.dir_x[i] = r.direction.x, p.ray.dir_y[i] = r.direction.y, p.ray.dir_z[i] = r.direction.z;
    p.ray.tnear[i] = r.tmin, p.ray.tfar[i] = r.tmax, p.ray.time[i] = 0.0f;
    p.ray.mask[i] = 0xFFFFFFFFu, p.ray.id[i] = 0, p.ray.flags[i] = 0;
    p.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
  }
}

template <class Packet>
void store_packet(const Packet& p, int count, mq::Hit* hits) {
  for (int i = 0; i < count; ++i)
    hits[i] = p.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID ? mq::Hit{}
                                                          : mq::Hit{p.ray.tfar[i], p.hit.primID[i], p.hit.u[i], p.hit.v[i]};
}

struct PointQueryData {
  const mq::Vec3* positions;
  const std::uint32_t* indices;
  mq::ClosestPoint* result;
};

// The closest-point-on-triangle callback: shrinks the query radius when it finds a closer triangle, as Embree's
// closest_point tutorial does.
bool closest_point_callback(RTCPointQueryFunctionArguments* args) {
  auto* d = static_cast<PointQueryData*>(args->userPtr);
  const std::uint32_t prim = args->primID;
  const mq::Vec3 p{args->query->x, args->query->y, args->query->z};
  const mq::Vec3 q = closest_point_on_triangle(p, d->positions[d->indices[3 * prim]],
                                               d->positions[d->indices[3 * prim + 1]],
                                               d->positions[d->indices[3 * prim + 2]]);
  const float dist = mq::length(q - p);
  if (dist < args->query->radius) {
    args->query->radius = dist;
    d->result->point = q;
    d->result->distance = dist;
    d->result->prim = prim;
    return true;
  }
  return false;
}

/// A mesh's vertices and indices in the layout Embree reads, padded for its 16-byte loads, made once per mesh and
/// kept for the run, so every Embree build uses them in place (rtcSetSharedGeometryBuffer), as meshquery uses a
/// Mesh made before its timed build: neither side's build time includes copying the caller's arrays.
struct SharedBuffers {
  std::vector<float> vertices;      // x y z per vertex, then 4 bytes of padding
  std::vector<unsigned> indices;    // 3 per triangle, then 4 bytes of padding
};

const SharedBuffers& shared_buffers(const BenchMesh& mesh) {
  static std::mutex mutex;
  static std::map<const BenchMesh*, SharedBuffers> cache;
  const std::lock_guard<std::mutex> lock(mutex);
  SharedBuffers& b = cache[&mesh];
  if (b.vertices.empty()) {
    b.vertices.resize(3 * mesh.positions.size() + 1, 0.0f);
    for (std::size_t i = 0; i < mesh.positions.size(); ++i)
      b.vertices[3 * i] = mesh.positions[i].x, b.vertices[3 * i + 1] = mesh.positions[i].y,
                     b.vertices[3 * i + 2] = mesh.positions[i].z;
    b.indices.assign(mesh.indices.begin(), mesh.indices.end());
    b.indices.push_back(0);
  }
  return b;
}

}  // namespace

void prepare_embree_buffers(const BenchMesh& mesh) { shared_buffers(mesh); }

struct EmbreeRef::Impl {
  RTCScene scene = nullptr;
  const BenchMesh* mesh = nullptr;
};

namespace {
RTCBuildQuality embree_quality(EmbreeQuality q) {
  return q == EmbreeQuality::high ? RTC_BUILD_QUALITY_HIGH : q == EmbreeQuality::low ? RTC_BUILD_QUALITY_LOW : RTC_BUILD_QUALITY_MEDIUM;
}
}  // namespace

EmbreeRef::EmbreeRef(const BenchMesh& mesh, EmbreeQuality quality, bool robust, int threads)
    : impl_(std::make_unique<Impl>()) {
  impl_->mesh = &mesh;
  std::int64_t before = 0;  // bytes before the build proper: the geometry buffers are not the structure
  in_arena(threads, [&] {
    RTCScene scene = rtcNewScene(device());
    rtcSetSceneFlags(scene, robust ? RTC_SCENE_FLAG_ROBUST : RTC_SCENE_FLAG_NONE);
    rtcSetSceneBuildQuality(scene, embree_quality(quality));
    RTCGeometry geom = rtcNewGeometry(device(), RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryBuildQuality(geom, embree_quality(quality));
    const SharedBuffers& buffers = shared_buffers(mesh);
    rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, buffers.vertices.data(), 0,
                               3 * sizeof(float), mesh.positions.size());
    rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, buffers.indices.data(), 0,
                               3 * sizeof(unsigned), mesh.triangle_count());
    before = g_embree_bytes.load();
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(scene);
    impl_->scene = scene;
  });
  if (rtcGetDeviceError(device()) != RTC_ERROR_NONE) throw std::runtime_error("Embree: scene build failed");
  bytes_ = static_cast<std::uint64_t>(g_embree_bytes.load() - before);
}

EmbreeRef::~EmbreeRef() {
  if (impl_ && impl_->scene) rtcReleaseScene(impl_->scene);
}

void EmbreeRef::intersect1(std::span<const mq::Ray> rays, std::span<mq::Hit> hits, int threads, bool coherent) const {
  RTCScene scene = impl_->scene;
  run_chunks(rays.size(), threads, 256, [&](std::size_t b, std::size_t e) {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
    for (std::size_t i = b; i < e; ++i) {
      RTCRayHit rh;
      to_embree(rays[i], rh);
      rtcIntersect1(scene, &ctx, &rh);
      hits[i] = from_embree(rh);
    }
  });
}

void EmbreeRef::intersect8(std::span<const mq::Ray> rays, std::span<mq::Hit> hits, int threads, bool coherent) const {
  RTCScene scene = impl_->scene;
  const std::size_t packets = (rays.size() + 7) / 8;
  run_chunks(packets, threads, 32, [&](std::size_t b, std::size_t e) {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
    alignas(32) RTCRayHit8 p;
    alignas(32) int valid[8];
    for (std::size_t k = b; k < e; ++k) {
      const int count = static_cast<int>(std::min<std::size_t>(8, rays.size() - 8 * k));
      load_packet<RTCRayHit8, 8>(&rays[8 * k], count, p, valid);
      rtcIntersect8(valid, scene, &ctx, &p);
      store_packet(p, count, &hits[8 * k]);
    }
  });
}

void EmbreeRef::intersect16(std::span<const mq::Ray> rays, std::span<mq::Hit> hits, int threads,
                            bool coherent) const {
  RTCScene scene = impl_->scene;
  const std::size_t packets = (rays.size() + 15) / 16;
  run_chunks(packets, threads, 16, [&](std::size_t b, std::size_t e) {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
    alignas(64) RTCRayHit16 p;
    alignas(64) int valid[16];
    for (std::size_t k = b; k < e; ++k) {
      const int count = static_cast<int>(std::min<std::size_t>(16, rays.size() - 16 * k));
      load_packet<RTCRayHit16, 16>(&rays[16 * k], count, p, valid);
      rtcIntersect16(valid, scene, &ctx, &p);
      store_packet(p, count, &hits[16 * k]);
    }
  });
}

void EmbreeRef::occluded1(std::span<const mq::Ray> rays, std::span<std::uint8_t> out, int threads) const {
  RTCScene scene = impl_->scene;
  run_chunks(rays.size(), threads, 256, [&](std::size_t b, std::size_t e) {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    for (std::size_t i = b; i < e; ++i) {
      RTCRayHit rh;
      to_embree(rays[i], rh);
      rtcOccluded1(scene, &ctx, &rh.ray);
      out[i] = rh.ray.tfar < 0.0f ? 1 : 0;  // Embree marks an occluded ray with tfar = -inf
    }
  });
}

void EmbreeRef::closest_points(std::span<const mq::Vec3> points, std::span<mq::ClosestPoint> out,
                               int threads) const {
  RTCScene scene = impl_->scene;
  const BenchMesh& mesh = *impl_->mesh;
  run_chunks(points.size(), threads, 16, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      out[i] = mq::ClosestPoint{};
      PointQueryData data{mesh.positions.data(), mesh.indices.data(), &out[i]};
      alignas(16) RTCPointQuery q;
      q.x = points[i].x, q.y = points[i].y, q.z = points[i].z, q.time = 0.0f, q.radius = mq::inf;
      RTCPointQueryContext ctx;
      rtcInitPointQueryContext(&ctx);
      rtcPointQuery(scene, &q, &ctx, closest_point_callback, &data);
    }
  });
}

std::string EmbreeRef::describe() {
  char buf[160];
  std::snprintf(buf, sizeof buf, "Embree %d.%d.%d (native packets 4/8/16: %d/%d/%d, TBB tasking)",
                RTC_VERSION_MAJOR, RTC_VERSION_MINOR, RTC_VERSION_PATCH,
                static_cast<int>(rtcGetDeviceProperty(device(), RTC_DEVICE_PROPERTY_NATIVE_RAY4_SUPPORTED)),
                static_cast<int>(rtcGetDeviceProperty(device(), RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED)),
                static_cast<int>(rtcGetDeviceProperty(device(), RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED)));
  return buf;
}

}  // namespace mqb
