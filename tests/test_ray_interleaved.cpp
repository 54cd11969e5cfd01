// The single-ray batch kernels (engine/src/query/ray_interleaved.hpp, ray_batch1.hpp) on a hand-made tree deeper
// than their stacks: the rays they cannot finish go to the per-ray kernel (`slow`), and no stack is overrun. Their
// answers on real trees are checked ray by ray in test_ray_kernels.cpp (check_all_kernels).
#include <doctest/doctest.h>

#include <memory>
#include <vector>

#include "bvh/bvh_scene.hpp"
#include "query/ray_batch1.hpp"
#include "query/ray_interleaved.hpp"
#include "support/width.hpp"

using namespace mq;
using mq::test::Width;

namespace {

/// A chain of `depth` nodes whose W child boxes all equal [-2, 2]^3: one lane links to the next node, the others
/// are leaves sharing one block with one triangle (prim 0, in the plane z = 0). With equal entry distances the
/// closest-hit kernel pops the last lane first: `inner_lane` is the lane it visits first, so each level leaves
/// W - 1 entries on the stack. `inner_farther`: the inner lane's box starts at z = -1.5 instead, so rays along +z
/// enter it last and the any-hit kernel (farthest child first) descends into it first, whatever its tie rule.
template <int W>
std::shared_ptr<const detail::BvhScene<W>> chain(int depth, int inner_lane, bool inner_farther = false) {
  auto nodes = std::make_shared<std::vector<detail::WideNode<W>>>(depth);
  auto blocks = std::make_shared<std::vector<detail::TriangleBlock<W>>>(1);
  detail::TriangleBlock<W>& b = (*blocks)[0];
  for (int l = 0; l < W; ++l) {
    b.v0_x[l] = -1, b.v0_y[l] = -1, b.v0_z[l] = 0;
    b.v1_x[l] = 1, b.v1_y[l] = -1, b.v1_z[l] = 0;
    b.v2_x[l] = 0, b.v2_y[l] = 1, b.v2_z[l] = 0;
    b.prim[l] = l == 0 ? 0 : invalid_prim;
  }
  for (int d = 0; d < depth; ++d) {
    detail::WideNode<W>& n = (*nodes)[d];
    for (int l = 0; l < W; ++l) {
      n.lo_x[l] = n.lo_y[l] = n.lo_z[l] = -2;
      n.hi_x[l] = n.hi_y[l] = n.hi_z[l] = 2;
      const bool inner = l == inner_lane && d + 1 < depth;
      if (inner && inner_farther) n.lo_z[l] = -1.5f;
      n.child[l] = inner ? detail::ChildRef::make_inner(static_cast<std::uint32_t>(d + 1))
                         : detail::ChildRef::make_leaf(0, 1);
      n.reserved[l] = 0;
    }
  }
  detail::BvhArrays<W> a;
  a.nodes = *nodes;
  a.blocks = *blocks;
  a.owner = std::make_shared<std::pair<decltype(nodes), decltype(blocks)>>(nodes, blocks);
  const std::vector<Vec3> v{{-1, -1, 0}, {1, -1, 0}, {0, 1, 0}};
  const std::vector<std::uint32_t> idx{0, 1, 2};
  return std::make_shared<detail::BvhScene<W>>(Mesh::from_indexed(v, idx), std::move(a));
}

/// What a batch kernel did with each ray: its hit, and how often it finished the ray itself (`done`) or handed it
/// to the per-ray kernel (`slow`, answered here by the scene).
struct KernelRun {
  std::vector<Hit> got;
  std::vector<int> done, slow;
};

/// Runs kernel(on_done, on_slow) over `rays` of `scene`, recording every callback.
template <class Scene, class Kernel>
KernelRun run_kernel(const Scene& scene, const std::vector<Ray>& rays, bool any_hit, const Kernel& kernel) {
  KernelRun r{std::vector<Hit>(rays.size()), std::vector<int>(rays.size(), 0), std::vector<int>(rays.size(), 0)};
  auto on_done = [&](std::size_t i, const Hit& h) { r.got[i] = h, ++r.done[i]; };
  auto on_slow = [&](std::size_t i) {
    ++r.slow[i];
    r.got[i] = any_hit ? Hit{0, scene.occluded(rays[i]) ? 0u : invalid_prim, 0, 0} : scene.intersect(rays[i]);
  };
  kernel(on_done, on_slow);
  return r;
}

}  // namespace

TEST_CASE_TEMPLATE("interleaved ray kernel: a tree deeper than the stacks goes to the per-ray kernel", T, Width<4>,
                   Width<8>) {
  constexpr int W = T::value;
  // Oblique rays (the fast box form) through the triangle, and one beside it.
  std::vector<Ray> rays;
  for (int i = 0; i < 5; ++i) rays.push_back({{0.05f * i, 0.02f, -5.0f}, {0.01f, 0.02f, 1.0f}});
  rays.push_back({{1.9f, 1.9f, -5.0f}, {0.001f, 0.002f, 1.0f}});
  for (const int depth : {8, 400}) {
    CAPTURE(depth);
    for (const bool any_hit : {false, true}) {
      CAPTURE(any_hit);
      const auto scene = chain<W>(depth, any_hit ? 0 : W - 1, any_hit);
      const auto [got, done, slow] = run_kernel(*scene, rays, any_hit, [&](auto& on_done, auto& on_slow) {
        if (any_hit)
          detail::trace_interleaved<W, true, 3>(scene->arrays(), rays.data(), 0, rays.size(), on_done, on_slow);
        else
          detail::trace_interleaved<W, false, 3>(scene->arrays(), rays.data(), 0, rays.size(), on_done, on_slow);
      });
      for (std::size_t i = 0; i < rays.size(); ++i) {
        CAPTURE(i);
        CHECK(done[i] + slow[i] == 1);
        const Hit ref = scene->intersect_reference(rays[i]);
        CHECK(got[i].prim == ref.prim);
        if (!any_hit && ref.is_hit()) CHECK(got[i].t == ref.t);
        CHECK(ref.is_hit() == (i < 5));
        // A ray that reaches the deep levels cannot finish in the interleaved kernel's stacks; a shallow tree
        // never needs the per-ray kernel for these rays.
        if (depth == 8) CHECK(slow[i] == 0);
        if (depth == 400) CHECK(slow[i] == 1);
      }
    }
  }
}

TEST_CASE_TEMPLATE("one-at-a-time ray batch kernel: deep trees and robust-form rays go to the per-ray kernel", T,
                   Width<4>, Width<8>) {
  constexpr int W = T::value;
  // Oblique rays (the fast box form) through the triangle, one beside it, and one axis-parallel ray through it
  // (a zero direction component: the robust box form, which this kernel leaves to the per-ray kernel).
  std::vector<Ray> rays;
  for (int i = 0; i < 5; ++i) rays.push_back({{0.05f * i, 0.02f, -5.0f}, {0.01f, 0.02f, 1.0f}});
  rays.push_back({{1.9f, 1.9f, -5.0f}, {0.001f, 0.002f, 1.0f}});
  rays.push_back({{0.1f, 0.1f, -5.0f}, {0.0f, 0.0f, 1.0f}});
  for (const int depth : {8, 400}) {
    CAPTURE(depth);
    for (const bool any_hit : {false, true}) {
      CAPTURE(any_hit);
      const auto scene = chain<W>(depth, any_hit ? 0 : W - 1, any_hit);
      const auto [got, done, slow] = run_kernel(*scene, rays, any_hit, [&](auto& on_done, auto& on_slow) {
        if (any_hit)
          detail::trace_batch1<W, true>(scene->arrays(), rays.data(), 0, rays.size(), on_done, on_slow);
        else
          detail::trace_batch1<W, false>(scene->arrays(), rays.data(), 0, rays.size(), on_done, on_slow);
      });
      for (std::size_t i = 0; i < rays.size(); ++i) {
        CAPTURE(i);
        CHECK(done[i] + slow[i] == 1);
        const Hit ref = scene->intersect_reference(rays[i]);
        CHECK(got[i].prim == ref.prim);
        if (!any_hit && ref.is_hit()) CHECK(got[i].t == ref.t);
        CHECK(ref.is_hit() == (i < 5 || i == 6));
        if (i == 6) {
          CHECK(slow[i] == 1);
        } else {
          if (depth == 8) CHECK(slow[i] == 0);
          if (depth == 400) CHECK(slow[i] == 1);
        }
      }
    }
  }
}
