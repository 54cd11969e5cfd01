// Triangle/box overlap by the separating axis theorem (Akenine-Moller 2001, "Fast 3D Triangle-Box Overlap
// Testing"): the 3 box face normals, the triangle normal and the 9 edge cross products. In double, relative to the
// box centre; every "separated" decision needs a gap larger than a relative 2^-40 of the magnitudes involved, so
// rounding can only turn "barely separated" into "overlap" (conservative, as the KD-tree's clipping needs).
#include <algorithm>
#include <cmath>

#include "math/dvec3.hpp"
#include "meshquery/geometry.hpp"

namespace mq {
namespace {

using detail::DVec3;

constexpr double slack = 0x1p-40;

/// True when the projections of the triangle (p0..p2 on `axis`) and of the box (radius r) are separated.
bool separated(double p0, double p1, double p2, double r, double magnitude) {
  const double lo = std::min({p0, p1, p2}), hi = std::max({p0, p1, p2});
  const double tol = slack * magnitude;
  return lo > r + tol || hi < -r - tol;
}

}  // namespace

bool triangle_overlaps_aabb(Vec3 a, Vec3 b, Vec3 c, const Aabb& box) {
  if (!is_finite(a) || !is_finite(b) || !is_finite(c) || !is_finite(box.lo) || !is_finite(box.hi)) return false;
  if (!(box.lo.x <= box.hi.x && box.lo.y <= box.hi.y && box.lo.z <= box.hi.z)) return false;
  const DVec3 lo(box.lo), hi(box.hi);
  const DVec3 centre = (lo + hi) * 0.5, h = (hi - lo) * 0.5;
  const DVec3 v[3] = {DVec3(a) - centre, DVec3(b) - centre, DVec3(c) - centre};
  double mag = std::max({h.x, h.y, h.z});
  for (const DVec3& p : v) mag = std::max({mag, std::fabs(p.x), std::fabs(p.y), std::fabs(p.z)});

  // 1. Box face normals: the triangle's bounding box against the box.
  if (separated(v[0].x, v[1].x, v[2].x, h.x, mag) || separated(v[0].y, v[1].y, v[2].y, h.y, mag) ||
      separated(v[0].z, v[1].z, v[2].z, h.z, mag))
    return false;

  // 2. The nine axes e_i x f_j (triangle edges x box axes). Degenerate (zero) axes separate nothing.
  const DVec3 e[3] = {v[1] - v[0], v[2] - v[1], v[0] - v[2]};
  for (const DVec3& edge : e) {
    const DVec3 axes[3] = {{0.0, -edge.z, edge.y}, {edge.z, 0.0, -edge.x}, {-edge.y, edge.x, 0.0}};
    for (const DVec3& ax : axes) {
      const double r = h.x * std::fabs(ax.x) + h.y * std::fabs(ax.y) + h.z * std::fabs(ax.z);
      const double scale = mag * (std::fabs(ax.x) + std::fabs(ax.y) + std::fabs(ax.z));
      if (separated(detail::dot(v[0], ax), detail::dot(v[1], ax), detail::dot(v[2], ax), r, scale)) return false;
    }
  }

  // 3. The triangle's plane.
  const DVec3 n = detail::cross(e[0], e[1]);
  const double r = h.x * std::fabs(n.x) + h.y * std::fabs(n.y) + h.z * std::fabs(n.z);
  const double d = detail::dot(n, v[0]);
  const double scale = mag * (std::fabs(n.x) + std::fabs(n.y) + std::fabs(n.z));
  return !separated(d, d, d, r, scale);
}

}  // namespace mq
