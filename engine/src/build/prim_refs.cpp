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

constexpr std::size_t chunk_size = std::size_t{1} << 13;

struct ChunkResult {
  std::size_t count = 0;
  BuildBox bounds, centroid_bounds;
};

}  // namespace

PrimRefs compute_prim_refs(const Mesh& mesh) {
  const std::size_t n = mesh.triangle_count();
  const std::size_t chunks = (n + chunk_size - 1) / chunk_size;
  std::vector<ChunkResult> partial(chunks);
  PrimRefs out;
  out.refs.resize(n);

  // One pass: chunk c writes its usable references, in id order, from slot c * chunk_size on.
  parallel_for(chunks, 1, [&](std::size_t cb, std::size_t ce) {
    for (std::size_t c = cb; c < ce; ++c) {
      ChunkResult& r = partial[c];
      PrimRef* dst = out.refs.data() + c * chunk_size;
      for (std::size_t i = c * chunk_size, e = std::min(n, i + chunk_size); i < e; ++i) {
        const Triangle t = mesh.triangle(i);
        if (!is_buildable(t)) continue;
        const PrimRef ref = make_ref(t, static_cast<std::uint32_t>(i));
        r.bounds.grow(ref.box);
        grow_centroid(r.centroid_bounds, ref);
        dst[r.count++] = ref;
      }
    }
  });
  // Close the gaps left by unusable triangles (none in the common case), in chunk order: deterministic.
  std::size_t k = 0;
  for (std::size_t c = 0; c < chunks; ++c) {
    const std::size_t from = c * chunk_size;
    if (k != from) std::copy(out.refs.begin() + from, out.refs.begin() + from + partial[c].count, out.refs.begin() + k);
    k += partial[c].count;
    // min/max are exact, so merging in any order gives the same bits; we merge in chunk order anyway.
    out.bounds.grow(partial[c].bounds);
    out.centroid_bounds.grow(partial[c].centroid_bounds);
  }
  out.refs.resize(k);
  return out;
}

}  // namespace mq::detail
