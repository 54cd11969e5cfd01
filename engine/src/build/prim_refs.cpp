#include "build/prim_refs.hpp"

#include "build/executor.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {
namespace {

using V = simd::vfloat<4>;

/// Vertex v as (x, y, z, junk): one 16-byte load, except for the last vertex (12 bytes left in the array).
V load_vertex(const Vec3* p, std::uint32_t v, std::size_t count) {
  if (v + std::size_t{1} < count) return simd::loadu<4>(&p[v].x);
  alignas(16) const float c[4] = {p[v].x, p[v].y, p[v].z, 0.0f};
  return simd::load<4>(c);
}

constexpr std::size_t chunk_size = std::size_t{1} << 13;

struct ChunkResult {
  std::size_t count = 0;
  BuildBox bounds, centroid_bounds;
};

/// References of triangles [begin, end) into dst (usable ones only, in id order); grows r's bounds. Four lanes at
/// once with the scalar definitions' exact operations: lo = min(min(v0, v1), v2) and hi = max(max(v0, v1), v2) as
/// std::min / std::max order them (the same bits, signed zeros included), centroid = 0.5 lo + 0.5 hi, and
/// is_buildable's test (|c| <= max_coordinate for all nine coordinates; NaN fails).
void refs_of_chunk(const Mesh& mesh, std::size_t begin, std::size_t end, PrimRef* dst, ChunkResult& r) {
  const Vec3* p = mesh.positions().data();
  const std::size_t nv = mesh.vertex_count();
  const std::uint32_t* idx = mesh.indices().data();
  const auto xyz = simd::mask_from_bits<4>(0x7);
  const V zero(0.0f), half(0.5f), limit(max_coordinate);
  V blo(inf), bhi(-inf), clo(inf), chi(-inf);
  std::size_t count = 0;
  for (std::size_t i = begin; i < end; ++i) {
    const V a = load_vertex(p, idx[3 * i], nv), b = load_vertex(p, idx[3 * i + 1], nv);
    const V c = load_vertex(p, idx[3 * i + 2], nv);
    const auto ok = simd::abs<4>(a) <= limit && simd::abs<4>(b) <= limit && simd::abs<4>(c) <= limit;
    if ((simd::movemask<4>(ok) & 0x7u) != 0x7u) continue;
    // std::min(x, y) is y < x ? y : x = min_or_acc(y, x); std::max(x, y) is x < y ? y : x = max_or_acc(y, x).
    const V lo = simd::select<4>(xyz, simd::min_or_acc<4>(c, simd::min_or_acc<4>(b, a)), zero);
    const V hi = simd::select<4>(xyz, simd::max_or_acc<4>(c, simd::max_or_acc<4>(b, a)), zero);
    PrimRef& ref = dst[count++];
    simd::store<4>(ref.box.lo, lo);
    simd::store<4>(ref.box.hi, hi);
    ref.set_id(static_cast<std::uint32_t>(i));
    blo = simd::min_or_acc<4>(lo, blo);
    bhi = simd::max_or_acc<4>(hi, bhi);
    // BuildBox::grow_point: std::min(lo, p) = min_or_acc(p, lo), std::max(hi, p) = max_or_acc(p, hi).
    const V centroid = half * lo + half * hi;
    clo = simd::min_or_acc<4>(centroid, clo);
    chi = simd::max_or_acc<4>(centroid, chi);
  }
  r.count = count;
  // Lane 3 (zero here) is meaningless to readers.
  simd::store<4>(r.bounds.lo, blo), simd::store<4>(r.bounds.hi, bhi);
  simd::store<4>(r.centroid_bounds.lo, clo), simd::store<4>(r.centroid_bounds.hi, chi);
}

}  // namespace

PrimRefs compute_prim_refs(const Mesh& mesh) {
  const std::size_t n = mesh.triangle_count();
  const std::size_t chunks = (n + chunk_size - 1) / chunk_size;
  std::vector<ChunkResult> partial(chunks);
  PrimRefs out;
  out.refs.resize(n);

  // One pass: chunk c writes its usable references, in id order, from slot c * chunk_size on.
  parallel_for(chunks, 1, [&](std::size_t cb, std::size_t ce) {
    for (std::size_t c = cb; c < ce; ++c)
      refs_of_chunk(mesh, c * chunk_size, std::min(n, (c + 1) * chunk_size), out.refs.data() + c * chunk_size,
                    partial[c]);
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
