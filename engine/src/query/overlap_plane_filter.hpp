#pragma once
// A cheap exact rejection in front of the triangle-triangle test of mesh-mesh queries: most leaf pairs whose
// boxes overlap are separated by the plane of one of the two triangles (the same first step as
// triangles_intersect, which decides it with up to six exact orient3d calls). Here the plane side of each corner
// is computed once in double with a proven error bound, and a pair is only rejected when all three corners of
// one triangle are beyond the bound on the same side of the other's plane: then the triangles share no point,
// so triangles_intersect (touching counts) would return false too, and the pairs found are unchanged. Anything
// in doubt (near-coplanar corners, a degenerate triangle, NaN or inf) goes to the exact test.
//
// Error bound (u = 2^-53; the inputs are floats, so every double difference is either 0 or at least 2^-149 in
// magnitude and no product of up to three differences under- or overflows double). With e1 = b - a, e2 = c - a,
// d = q - a (each difference rounded once: relative error u), the computed normal component
// n_x = e1y e2z - e1z e2y is within 4.1u N_x of the exact one, where N_x = |e1y e2z| + |e1z e2y| (two products
// and a difference, plus the rounding of the differences); the computed dot n.d is then within
// (4.1u + 1.01u + 3.01u) sum_c N_c |d_c| < 8.2u sum_c N_c |d_c| of the exact orient3d value. The filter uses
// 16u sum_c N_c |d_c| (computed, its own rounding is a few u relative), so a side it reports is the exact side.
#include "meshquery/mesh.hpp"

namespace mq::detail {

/// True when every corner of `t` lies strictly on one side of the plane of `s`, proven (see above). False when in
/// doubt, so `true` implies !triangles_intersect(s, t).
inline bool strictly_beyond_plane(const Triangle& s, const Triangle& t) {
  const double ax = s.v0.x, ay = s.v0.y, az = s.v0.z;
  const double e1x = double(s.v1.x) - ax, e1y = double(s.v1.y) - ay, e1z = double(s.v1.z) - az;
  const double e2x = double(s.v2.x) - ax, e2y = double(s.v2.y) - ay, e2z = double(s.v2.z) - az;
  const double nx = e1y * e2z - e1z * e2y, ny = e1z * e2x - e1x * e2z, nz = e1x * e2y - e1y * e2x;
  auto abs = [](double v) { return v < 0.0 ? -v : v; };
  const double mx = abs(e1y * e2z) + abs(e1z * e2y), my = abs(e1z * e2x) + abs(e1x * e2z),
               mz = abs(e1x * e2y) + abs(e1y * e2x);
  int above = 0, below = 0;
  for (const Vec3& q : {t.v0, t.v1, t.v2}) {
    const double dx = double(q.x) - ax, dy = double(q.y) - ay, dz = double(q.z) - az;
    const double side = nx * dx + ny * dy + nz * dz;
    const double bound = 0x1p-49 * (mx * abs(dx) + my * abs(dy) + mz * abs(dz));
    above += side > bound;
    below += side < -bound;
  }
  return above == 3 || below == 3;
}

/// True when one triangle is strictly beyond the other's plane (proven): the pair cannot intersect.
inline bool plane_separated(const Triangle& a, const Triangle& b) {
  return strictly_beyond_plane(a, b) || strictly_beyond_plane(b, a);
}

}  // namespace mq::detail
