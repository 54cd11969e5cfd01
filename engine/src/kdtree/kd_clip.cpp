#include "kdtree/kd_clip.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace mq::detail {
namespace {

struct DVec3 {
  double c[3];
};

// A convex polygon: a triangle clipped by at most 6 planes has at most 3 + 6 = 9 vertices.
struct Polygon {
  std::array<DVec3, 12> v;
  int n = 0;
};

// Keeps the part of `in` with sign * (x[axis] - bound) <= 0 (sign = +1: x <= bound, sign = -1: x >= bound).
// Points exactly on the plane are inside, and crossing points get exactly `bound` on the clip axis.
void clip_plane(const Polygon& in, Polygon& out, int axis, double bound, double sign) {
  out.n = 0;
  for (int i = 0; i < in.n; ++i) {
    const DVec3& p = in.v[i];
    const DVec3& q = in.v[(i + 1) % in.n];
    const double dp = sign * (p.c[axis] - bound);
    const double dq = sign * (q.c[axis] - bound);
    if (dp <= 0) out.v[out.n++] = p;
    if ((dp < 0 && dq > 0) || (dp > 0 && dq < 0)) {
      const double s = dp / (dp - dq);
      DVec3 r;
      for (int k = 0; k < 3; ++k) r.c[k] = p.c[k] + s * (q.c[k] - p.c[k]);
      r.c[axis] = bound;
      out.v[out.n++] = r;
    }
  }
}

float round_down(double x) {
  float f = static_cast<float>(x);
  return static_cast<double>(f) > x ? std::nextafter(f, -inf) : f;
}
float round_up(double x) {
  float f = static_cast<float>(x);
  return static_cast<double>(f) < x ? std::nextafter(f, inf) : f;
}

}  // namespace

Aabb clip_triangle_to_box(const Triangle& t, const Aabb& box) {
  Polygon a, b;
  for (const Vec3& p : {t.v0, t.v1, t.v2}) a.v[a.n++] = DVec3{{double(p.x), double(p.y), double(p.z)}};
  for (int axis = 0; axis < 3 && a.n > 0; ++axis) {
    clip_plane(a, b, axis, double(box.lo[axis]), -1.0);
    if (b.n == 0) return {};
    clip_plane(b, a, axis, double(box.hi[axis]), +1.0);
  }
  if (a.n == 0) return {};
  double lo[3] = {inf, inf, inf}, hi[3] = {-inf, -inf, -inf};
  for (int i = 0; i < a.n; ++i)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], a.v[i].c[k]);
      hi[k] = std::max(hi[k], a.v[i].c[k]);
    }
  Aabb r;
  r.lo = {std::max(round_down(lo[0]), box.lo.x), std::max(round_down(lo[1]), box.lo.y),
          std::max(round_down(lo[2]), box.lo.z)};
  r.hi = {std::min(round_up(hi[0]), box.hi.x), std::min(round_up(hi[1]), box.hi.y),
          std::min(round_up(hi[2]), box.hi.z)};
  return r;
}

}  // namespace mq::detail
