#include "io/tree_format.hpp"

#include "meshquery/mesh.hpp"

#include <algorithm>
#include <new>
#include <vector>

// xxHash used header-only. GCC 12 reports false -Warray-bounds / -Wuninitialized positives inside its inlined
// AVX-512 code paths (instantiated in this file only), so those are silenced for this translation unit.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Warray-bounds"
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#define XXH_INLINE_ALL
#include <xxhash.h>

namespace mq::detail::tree_file {

const char* section_name(std::uint32_t kind) {
  switch (static_cast<SectionKind>(kind)) {
    case SectionKind::positions: return "positions";
    case SectionKind::indices: return "indices";
    case SectionKind::bvh_nodes: return "bvh_nodes";
    case SectionKind::bvh_blocks: return "bvh_blocks";
    case SectionKind::kd_nodes: return "kd_nodes";
    case SectionKind::kd_prims: return "kd_prims";
    case SectionKind::kd_bounds: return "kd_bounds";
  }
  return "unknown";
}

std::uint64_t checksum(const void* data, std::size_t size) { return XXH3_64bits(data, size); }

IncrementalChecksum::IncrementalChecksum(const void* data, std::size_t size)
    : data_(static_cast<const unsigned char*>(data)), size_(size), state_(XXH3_createState()) {
  if (state_ == nullptr) throw std::bad_alloc();
  XXH3_64bits_reset(static_cast<XXH3_state_t*>(state_));
}

IncrementalChecksum::~IncrementalChecksum() { XXH3_freeState(static_cast<XXH3_state_t*>(state_)); }

void IncrementalChecksum::advance_to(std::size_t end) {
  end = std::min(end, size_);
  if (end <= done_) return;
  XXH3_64bits_update(static_cast<XXH3_state_t*>(state_), data_ + done_, end - done_);
  done_ = end;
}

std::uint64_t IncrementalChecksum::digest() {
  advance_to(size_);
  return XXH3_64bits_digest(static_cast<XXH3_state_t*>(state_));
}

std::uint64_t hash_triangles(const Mesh& mesh) {
  XXH3_state_t state;
  XXH3_64bits_reset(&state);
  constexpr std::size_t chunk = 4096;  // triangles per update
  std::vector<Vec3> corners;
  corners.reserve(3 * chunk);
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    const Triangle tri = mesh.triangle(t);
    corners.insert(corners.end(), {tri.v0, tri.v1, tri.v2});
    if (corners.size() == 3 * chunk || t + 1 == mesh.triangle_count()) {
      XXH3_64bits_update(&state, corners.data(), corners.size() * sizeof(Vec3));
      corners.clear();
    }
  }
  return XXH3_64bits_digest(&state);
}

}  // namespace mq::detail::tree_file
