#pragma once
/// \file types.hpp
/// The plain value types every meshquery query takes and returns. All are trivially copyable, with fixed sizes
/// that match the binary record formats of the CLI (see README), so spans of them can be read from and written to
/// files directly.
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>

namespace mq {

/// Positive infinity in float32: the "no limit" value for tmax and max_dist, and the t of a miss.
inline constexpr float inf = std::numeric_limits<float>::infinity();

/// Primitive id of "no triangle": a ray miss, a closest-point query with nothing within range.
inline constexpr std::uint32_t invalid_prim = 0xFFFFFFFFu;

/// A 3-component float32 vector: positions, directions. 12 bytes, no padding.
struct Vec3 {
  float x = 0, y = 0, z = 0;

  constexpr float operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  friend constexpr Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
  friend constexpr Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
  friend constexpr Vec3 operator-(Vec3 a) { return {-a.x, -a.y, -a.z}; }
  friend constexpr Vec3 operator*(Vec3 a, float s) { return {a.x * s, a.y * s, a.z * s}; }
  friend constexpr Vec3 operator*(float s, Vec3 a) { return {a.x * s, a.y * s, a.z * s}; }
  friend constexpr bool operator==(Vec3 a, Vec3 b) = default;
};

/// Dot product.
constexpr float dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
/// Cross product a x b.
constexpr Vec3 cross(Vec3 a, Vec3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
/// Euclidean length.
inline float length(Vec3 a) { return std::sqrt(dot(a, a)); }
/// True when all three components are finite (not NaN, not +-inf).
inline bool is_finite(Vec3 a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }

/// The largest |coordinate| a mesh vertex may have to take part in queries (about sqrt(FLT_MAX) / 10, so squared
/// distances and cross products of differences cannot overflow float32). Triangles with a vertex beyond it, or
/// with a NaN/inf coordinate, keep their ids but are skipped by every structure: never hit, never closest.
inline constexpr float max_coordinate = 1.8e18f;

/// True when `a` is finite and every |component| <= max_coordinate.
inline bool is_usable(Vec3 a) {
  return std::fabs(a.x) <= max_coordinate && std::fabs(a.y) <= max_coordinate && std::fabs(a.z) <= max_coordinate;
}

/// An axis-aligned box [lo, hi]. The default box is empty (lo = +inf, hi = -inf), so growing it by points works.
struct Aabb {
  Vec3 lo{inf, inf, inf};
  Vec3 hi{-inf, -inf, -inf};

  constexpr bool is_empty() const { return !(lo.x <= hi.x && lo.y <= hi.y && lo.z <= hi.z); }
  constexpr void grow(Vec3 p) {
    lo = {lo.x < p.x ? lo.x : p.x, lo.y < p.y ? lo.y : p.y, lo.z < p.z ? lo.z : p.z};
    hi = {hi.x > p.x ? hi.x : p.x, hi.y > p.y ? hi.y : p.y, hi.z > p.z ? hi.z : p.z};
  }
  constexpr void grow(const Aabb& b) {
    grow(b.lo);
    grow(b.hi);
  }
  constexpr Vec3 extent() const { return hi - lo; }
  /// Surface area; 0 for an empty box.
  constexpr float surface_area() const {
    if (is_empty()) return 0.0f;
    Vec3 e = extent();
    return 2.0f * (e.x * e.y + e.y * e.z + e.z * e.x);
  }
};

/// A ray r(t) = origin + t * direction for t in [tmin, tmax], both ends inclusive. The direction need not be unit
/// length (t is then in units of |direction|). 32 bytes: the RAYS file record (ox oy oz dx dy dz tmin tmax).
/// A ray with NaN/inf in origin or direction, a zero direction, or tmin > tmax never hits anything.
struct Ray {
  Vec3 origin;
  Vec3 direction;
  float tmin = 0.0f;
  float tmax = inf;
};

/// The result of a ray query. P = (1-u-v)*v0 + u*v1 + v*v2 on triangle `prim`. A miss has prim == invalid_prim and
/// t == +inf. 16 bytes: the HITS file record (t, prim, u, v).
struct Hit {
  float t = inf;
  std::uint32_t prim = invalid_prim;
  float u = 0.0f, v = 0.0f;

  constexpr bool is_hit() const { return prim != invalid_prim; }
};

/// The closest point on a mesh to a query point: point = (1-u-v)*v0 + u*v1 + v*v2 on triangle `prim`, at Euclidean
/// `distance`. Nothing within range: prim == invalid_prim and distance == +inf. 32 bytes: the CLI's closest-point
/// record (cx cy cz distance u v prim 0).
struct ClosestPoint {
  Vec3 point;
  float distance = inf;
  float u = 0.0f, v = 0.0f;
  std::uint32_t prim = invalid_prim;
  std::uint32_t reserved = 0;

  constexpr bool is_found() const { return prim != invalid_prim; }
};

/// A pair of intersecting triangles, `a` from the first mesh and `b` from the second. 8 bytes: the PAIRS record.
/// Ordered lexicographically by (a, b).
struct PrimPair {
  std::uint32_t a = invalid_prim, b = invalid_prim;
  friend constexpr auto operator<=>(PrimPair, PrimPair) = default;
};

/// A rigid (or any affine) transform as a row-major 4x4 matrix acting on column vectors: p' = M * (p, 1).
/// Only the top three rows are used; the bottom row is expected to be (0, 0, 0, 1).
struct Transform {
  float m[4][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};

  constexpr Vec3 apply_point(Vec3 p) const {
    return {m[0][0] * p.x + m[0][1] * p.y + m[0][2] * p.z + m[0][3],
            m[1][0] * p.x + m[1][1] * p.y + m[1][2] * p.z + m[1][3],
            m[2][0] * p.x + m[2][1] * p.y + m[2][2] * p.z + m[2][3]};
  }
};

/// Every error meshquery reports (bad input mesh, bad tree file, invalid options) is an mq::Error whose message
/// says what is wrong and where. Objects an operation would have produced are never left half-built.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

static_assert(sizeof(Vec3) == 12);
static_assert(sizeof(Ray) == 32);
static_assert(sizeof(Hit) == 16);
static_assert(sizeof(ClosestPoint) == 32);
static_assert(sizeof(PrimPair) == 8);

}  // namespace mq
