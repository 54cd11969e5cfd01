#pragma once
// The exact triangle-triangle test every mesh-mesh query decides with. TEMPORARY body (separating axes in
// double) until geometry.hpp's triangles_intersect lands.
#include <cmath>

#include "meshquery/mesh.hpp"

namespace mq::detail {

inline bool tri_tri(const Triangle& a, const Triangle& b) {
  struct D { double x, y, z; };
  auto sub = [](Vec3 s, Vec3 t) { return D{double(s.x) - t.x, double(s.y) - t.y, double(s.z) - t.z}; };
  auto cr = [](D s, D t) { return D{s.y * t.z - s.z * t.y, s.z * t.x - s.x * t.z, s.x * t.y - s.y * t.x}; };
  const Vec3 av[3] = {a.v0, a.v1, a.v2}, bv[3] = {b.v0, b.v1, b.v2};
  for (const Vec3& v : av) if (!is_finite(v)) return false;
  for (const Vec3& v : bv) if (!is_finite(v)) return false;
  D ea[3] = {sub(a.v1, a.v0), sub(a.v2, a.v1), sub(a.v0, a.v2)};
  D eb[3] = {sub(b.v1, b.v0), sub(b.v2, b.v1), sub(b.v0, b.v2)};
  D axes[17];
  int n = 0;
  D na = cr(ea[0], ea[1]), nb = cr(eb[0], eb[1]);
  axes[n++] = na;
  axes[n++] = nb;
  for (auto& x : ea) for (auto& y : eb) axes[n++] = cr(x, y);
  for (auto& x : ea) axes[n++] = cr(na, x);
  for (auto& x : eb) axes[n++] = cr(nb, x);
  for (int k = 0; k < n; ++k) {
    const D ax = axes[k];
    auto proj = [&](Vec3 v) { return double(v.x) * ax.x + double(v.y) * ax.y + double(v.z) * ax.z; };
    double alo = INFINITY, ahi = -INFINITY, blo = INFINITY, bhi = -INFINITY;
    for (const Vec3& v : av) { double p = proj(v); alo = std::fmin(alo, p); ahi = std::fmax(ahi, p); }
    for (const Vec3& v : bv) { double p = proj(v); blo = std::fmin(blo, p); bhi = std::fmax(bhi, p); }
    if (ahi < blo || bhi < alo) return false;
  }
  return true;
}

}  // namespace mq::detail
