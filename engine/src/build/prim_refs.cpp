#include "build/prim_refs.hpp"

#include "build/executor.hpp"

namespace mq::detail {
namespace {

PrimRef make_ref(const Triangle& t, std::uint32_t id) {
  PrimRef r;
  for (int k = 0; k < 3; ++k) {
    r.box.lo[k] = std::min(std::min(t.v0[k], t.v1[k]), t.v2[k]);
    r.box.hi[k] = std::max(std::max(t.v0[k], t.v1[k]), t.v2[k]);
  }
  r.box.hi[3] = 0.0f;
  r.set_id(id);
  return r;
}

void grow_centroid(BuildBox& cb, const PrimRef& r) {
  float c[4] = {r.centroid(0), r.centroid(1), r.centroid(2), 0.0f};
  cb.grow_point(c);
}

constexpr std::size_t chunk_size = std::size_t{1} << 15;

struct ChunkResult {
  std::size_t count = 0;
  BuildBox bounds, centroid_bounds;
};

}  // namespace

bool is_buildable(const Triangle& t) { return is_finite(t.v0) && is_finite(t.v1) && is_finite(t.v2); }

PrimRefs compute_prim_refs(const Mesh& mesh) {
  const std::size_t n = mesh.triangle_count();
  const std::size_t chunks = (n + chunk_size - 1) / chunk_size;
  std::vector<ChunkResult> partial(chunks);

  // Pass 1: per-chunk counts of usable triangles (the fixed chunking makes the result thread-count independent).
  parallel_for(chunks, 1, [&](std::size_t cb, std::size_t ce) {
    for (std::size_t c = cb; c < ce; ++c)
      for (std::size_t i = c * chunk_size, e = std::min(n, i + chunk_size); i < e; ++i)
        partial[c].count += is_buildable(mesh.triangle(i)) ? 1 : 0;
  });
  std::vector<std::size_t> offset(chunks + 1, 0);
  for (std::size_t c = 0; c < chunks; ++c) offset[c + 1] = offset[c] + partial[c].count;

  // Pass 2: each chunk writes its slice of references (ascending ids) and its bounds.
  PrimRefs out;
  out.refs.resize(offset[chunks]);
  parallel_for(chunks, 1, [&](std::size_t cb, std::size_t ce) {
    for (std::size_t c = cb; c < ce; ++c) {
      std::size_t k = offset[c];
      for (std::size_t i = c * chunk_size, e = std::min(n, i + chunk_size); i < e; ++i) {
        Triangle t = mesh.triangle(i);
        if (!is_buildable(t)) continue;
        PrimRef r = make_ref(t, static_cast<std::uint32_t>(i));
        partial[c].bounds.grow(r.box);
        grow_centroid(partial[c].centroid_bounds, r);
        out.refs[k++] = r;
      }
    }
  });
  // min/max are exact, so merging in any order gives the same bits; we merge in chunk order anyway.
  for (const ChunkResult& r : partial) {
    out.bounds.grow(r.bounds);
    out.centroid_bounds.grow(r.centroid_bounds);
  }
  return out;
}

}  // namespace mq::detail
