// The packet frustum (engine/src/query/packet_frustum.hpp) must be conservative: every child box that some ray's
// own packet box test accepts is kept. Checked directly on boxes built to touch the rays exactly (degenerate
// boxes at points on a ray, boxes whose face holds the ray's entry point), far from the origin too, and on random
// boxes; its per-child entry bound must lie below every hitting ray's entry distance. The root pre-test
// (rays_reaching_root) must keep every ray that hits some child box of the node. The end-to-end
// packet-vs-single comparisons live in test_ray_kernels.cpp.
#include <doctest/doctest.h>

#include <cmath>
#include <random>
#include <vector>

#include "query/ray_packet.hpp"

namespace {

using namespace mq;
using namespace mq::detail;
using namespace mq::detail::packet_detail;

template <int P>
std::vector<Ray> coherent_packet(std::mt19937& rng, Vec3 origin, bool jitter_origins, float spread) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const Vec3 axis = {0.6f + 0.2f * u(rng), 0.3f + 0.2f * u(rng), 0.7f + 0.2f * u(rng)};  // one octant
  std::vector<Ray> rays(P);
  for (Ray& r : rays) {
    r.origin = origin;
    if (jitter_origins) r.origin = r.origin + Vec3{u(rng), u(rng), u(rng)} * 1e-3f * (1.0f + std::fabs(origin.x));
    r.direction = axis + Vec3{u(rng), u(rng), u(rng)} * spread;
    r.tmin = 0.0f;
    r.tmax = inf;
  }
  return rays;
}

/// A node whose W children are boxes `boxes[first, first + W)` (fewer: the rest empty).
template <int W>
WideNode<W> make_node(const std::vector<Aabb>& boxes, std::size_t first) {
  WideNode<W> n{};
  for (int k = 0; k < W; ++k) {
    const bool used = first + k < boxes.size();
    const Aabb b = used ? boxes[first + k] : Aabb{};
    n.lo_x[k] = b.lo.x, n.lo_y[k] = b.lo.y, n.lo_z[k] = b.lo.z;
    n.hi_x[k] = b.hi.x, n.hi_y[k] = b.hi.y, n.hi_z[k] = b.hi.z;
    n.child[k] = used ? ChildRef::make_inner(1) : ChildRef::empty;
  }
  return n;
}

template <int W, int P>
void check_conservative(double offset, bool jitter, float spread) {
  std::mt19937 rng(1234 + static_cast<unsigned>(offset) + (jitter ? 7 : 0));
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  int kept_by_rays = 0, culled = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Vec3 origin = {float(offset) + u(rng), float(offset) * 0.5f + u(rng), -float(offset) + u(rng)};
    const std::vector<Ray> rays = coherent_packet<P>(rng, origin, jitter, spread);
    PacketRays<P> pk;
    std::uint32_t valid = 0, packet = 0;
    setup<P>(rays, pk, valid, packet);
    REQUIRE(packet == (P == 32 ? ~0u : (1u << P) - 1u));
    PacketFrustum<W> f;
    make_packet_frustum<W>(pk, packet, f);
    REQUIRE(f.usable);
    // Boxes touching the rays exactly: a point on ray i (degenerate box), a box whose lo corner is that point,
    // a box just beside it, and random boxes around the packet.
    std::vector<Aabb> boxes;
    for (int j = 0; j < 4 * W; ++j) {
      const Ray& r = rays[rng() % P];
      const float t = 0.5f + 20.0f * u(rng);
      const Vec3 p = r.origin + r.direction * t;
      const float s = 0.01f * (1.0f + u(rng));
      switch (j % 4) {
        case 0: boxes.push_back({p, p}); break;
        case 1: boxes.push_back({p, p + Vec3{s, s, s}}); break;
        case 2: boxes.push_back({p - Vec3{s, s, s}, p}); break;
        default: {
          const Vec3 c = origin + Vec3{u(rng), u(rng), u(rng)} * 30.0f;
          boxes.push_back({c, c + Vec3{u(rng), u(rng), u(rng)} * 3.0f});
        }
      }
    }
    for (std::size_t first = 0; first < boxes.size(); first += W) {
      const WideNode<W> node = make_node<W>(boxes, first);
      simd::vfloat<W> entry;
      const std::uint32_t frustum = frustum_children<W>(node, f, inf, entry);
      // The root pre-test (rays_reaching_root) keeps every ray that hits some child box of the node.
      const std::uint32_t reaching = rays_reaching_root<W, P>(node, pk);
      alignas(64) float bound[W];
      simd::store<W>(bound, entry);
      for (int k = 0; k < W; ++k) {
        if (ChildRef::is_empty(node.child[k])) continue;
        alignas(64) float tnear[P];
        const std::uint32_t hit = intersect_child<W, P>(node, k, pk, tnear) & packet;
        if (hit == 0) {
          culled += ((frustum >> k) & 1u) ? 0 : 1;
          continue;
        }
        ++kept_by_rays;
        CAPTURE(offset);
        CAPTURE(first + k);
        CHECK((hit & ~reaching) == 0u);
        CHECK(((frustum >> k) & 1u) == 1u);
        // The entry bound (the coherent traversal's sort and cull key) is below every hitting ray's entry.
        for (std::uint32_t m = hit; m; m = simd::clear_first(m)) {
          const int i = simd::first_bit(m);
          if (!(bound[k] <= tnear[i])) {
            CAPTURE(i);
            CAPTURE(bound[k]);
            CAPTURE(tnear[i]);
            CHECK(bound[k] <= tnear[i]);
          }
        }
      }
    }
  }
  CHECK(kept_by_rays > 100);  // the constructed boxes do touch rays
  // Near the origin the frustum also culls (far from it, the per-ray constants org/d spread too widely to).
  if (offset == 0.0) CHECK(culled > 10);
}

}  // namespace

TEST_CASE("packet frustum: never culls a child a ray of the packet enters") {
  // spread 0.004: a 4x4 tile of a 1024^2 camera; spread 0 (identical rays): the frustum is as tight as one ray,
  // so only its rounding margins keep the touching boxes.
  for (double offset : {0.0, 1e3, 1e5}) {
    for (float spread : {0.004f, 0.0f}) {
      check_conservative<8, 16>(offset, false, spread);
      check_conservative<4, 16>(offset, false, spread);
      check_conservative<8, 8>(offset, false, spread);
    }
    check_conservative<8, 16>(offset, true, 0.004f);
  }
}

TEST_CASE("packet frustum: mixed octants disable culling") {
  std::vector<Ray> rays(16, Ray{{0, 0, 0}, {1, 1, 1}, 0.0f, inf});
  rays[5].direction = {1, -1, 1};
  PacketRays<16> pk;
  std::uint32_t valid = 0, packet = 0;
  setup<16>(rays, pk, valid, packet);
  PacketFrustum<8> f;
  make_packet_frustum<8>(pk, packet, f);
  CHECK_FALSE(f.usable);
  make_packet_frustum<8>(pk, packet & ~(1u << 5), f);  // without the odd ray: one octant
  CHECK(f.usable);
}
