#pragma once
// Leaf triangles as structure-of-arrays blocks of W, so one SIMD ray/triangle test covers W triangles.
#include <cstdint>

namespace mq::detail {

/// W triangles in SoA form. The three vertices are stored exactly as in the mesh (not v0 + edges): the watertight
/// test (Woop, Benthin, Wald 2013) needs both triangles of a shared edge to see bitwise-identical edge endpoints.
/// Padding lanes: prim == invalid_prim (0xFFFFFFFF) and vertices copied from lane 0 (finite); kernels must mask
/// them by prim. W = 4: 160 bytes (144 floats + 16 ids); W = 8: 320 bytes (288 + 32).
template <int W>
struct alignas(W * 8) TriangleBlock {
  float v0_x[W], v0_y[W], v0_z[W];
  float v1_x[W], v1_y[W], v1_z[W];
  float v2_x[W], v2_y[W], v2_z[W];
  std::uint32_t prim[W];
};

static_assert(sizeof(TriangleBlock<4>) == 160);
static_assert(sizeof(TriangleBlock<8>) == 320);

}  // namespace mq::detail
