// Exact orientation predicates: filtered double evaluation, exact expansion fallback (Shewchuk 1997). Our own
// compact implementation: expansions are grown one exact term at a time (Grow-Expansion with zero elimination),
// which is slow but only runs when the double filter cannot decide.
#include "math/predicates.hpp"

#include <cmath>

namespace mq::detail {
namespace {

// Error-free transformations. The compiler may contract a*b-c into an FMA elsewhere, but these are exact as
// written: two_sum has no products, two_prod takes its error term from an explicit fma.
inline void two_sum(double a, double b, double& s, double& e) {
  s = a + b;
  const double bv = s - a;
  const double av = s - bv;
  e = (a - av) + (b - bv);
}
inline void two_prod(double a, double b, double& p, double& e) {
  p = a * b;
  e = std::fma(a, b, -p);
}

/// A nonoverlapping expansion: the exact value is the sum of c[0..n), in increasing magnitude, no zeros.
/// 256 terms covers the largest product below (3 x 2 x 16 x 2 = 192 terms before elimination).
struct Expansion {
  double c[256];
  int n = 0;

  void add(double b) {  // Grow-Expansion (Shewchuk, Theorem 10) with zero elimination
    double q = b;
    int k = 0;
    for (int i = 0; i < n; ++i) {
      double s, h;
      two_sum(q, c[i], s, h);
      if (h != 0.0) c[k++] = h;
      q = s;
    }
    if (q != 0.0) c[k++] = q;
    n = k;
  }
  void add(const Expansion& e, double sign) {
    for (int i = 0; i < e.n; ++i) add(sign * e.c[i]);
  }
  int sign() const { return n == 0 ? 0 : (c[n - 1] > 0.0 ? 1 : -1); }
};

/// The exact difference a - b of two floats (two terms at most).
Expansion difference(float a, float b) {
  Expansion e;
  double s, err;
  two_sum(double(a), -double(b), s, err);
  e.add(err);
  e.add(s);
  return e;
}

/// out += sign * x * y, exactly.
void add_product(Expansion& out, const Expansion& x, const Expansion& y, double sign) {
  for (int i = 0; i < x.n; ++i)
    for (int j = 0; j < y.n; ++j) {
      double p, e;
      two_prod(x.c[i], y.c[j], p, e);
      out.add(sign * e);
      out.add(sign * p);
    }
}

/// x*y - z*w, exactly.
Expansion minor2(const Expansion& x, const Expansion& y, const Expansion& z, const Expansion& w) {
  Expansion m;
  add_product(m, x, y, 1.0);
  add_product(m, z, w, -1.0);
  return m;
}

}  // namespace

int orient2d_exact(Point2 a, Point2 b, Point2 c) {
  const Expansion acx = difference(a.x, c.x), acy = difference(a.y, c.y), bcx = difference(b.x, c.x),
                  bcy = difference(b.y, c.y);
  return minor2(acx, bcy, acy, bcx).sign();
}

int orient3d_exact(Vec3 a, Vec3 b, Vec3 c, Vec3 d) {
  const Expansion adx = difference(a.x, d.x), ady = difference(a.y, d.y), adz = difference(a.z, d.z);
  const Expansion bdx = difference(b.x, d.x), bdy = difference(b.y, d.y), bdz = difference(b.z, d.z);
  const Expansion cdx = difference(c.x, d.x), cdy = difference(c.y, d.y), cdz = difference(c.z, d.z);
  Expansion det;
  add_product(det, adx, minor2(bdy, cdz, bdz, cdy), 1.0);
  add_product(det, bdx, minor2(cdy, adz, cdz, ady), 1.0);
  add_product(det, cdx, minor2(ady, bdz, adz, bdy), 1.0);
  return det.sign();
}

int orient2d(Point2 a, Point2 b, Point2 c) {
  const double detleft = (double(a.x) - c.x) * (double(b.y) - c.y);
  const double detright = (double(a.y) - c.y) * (double(b.x) - c.x);
  const double det = detleft - detright;
  // Shewchuk's ccwerrboundA = (3 + 16 eps) eps, eps = 2^-53, rounded up.
  const double bound = 3.4e-16 * (std::fabs(detleft) + std::fabs(detright));
  if (det > bound) return 1;
  if (-det > bound) return -1;
  return orient2d_exact(a, b, c);
}

int orient3d(Vec3 a, Vec3 b, Vec3 c, Vec3 d) {
  const double adx = double(a.x) - d.x, ady = double(a.y) - d.y, adz = double(a.z) - d.z;
  const double bdx = double(b.x) - d.x, bdy = double(b.y) - d.y, bdz = double(b.z) - d.z;
  const double cdx = double(c.x) - d.x, cdy = double(c.y) - d.y, cdz = double(c.z) - d.z;
  const double bc = bdy * cdz, cb = bdz * cdy, ca = cdy * adz, ac = cdz * ady, ab = ady * bdz, ba = adz * bdy;
  const double det = adx * (bc - cb) + bdx * (ca - ac) + cdx * (ab - ba);
  const double permanent = (std::fabs(bc) + std::fabs(cb)) * std::fabs(adx) +
                           (std::fabs(ca) + std::fabs(ac)) * std::fabs(bdx) +
                           (std::fabs(ab) + std::fabs(ba)) * std::fabs(cdx);
  // Shewchuk's o3derrboundA = (7 + 56 eps) eps, eps = 2^-53, rounded up. Float inputs never under- or overflow
  // here (|products| stay within 1e-135 .. 1e117).
  const double bound = 7.8e-16 * permanent;
  if (det > bound) return 1;
  if (-det > bound) return -1;
  return orient3d_exact(a, b, c, d);
}

}  // namespace mq::detail
