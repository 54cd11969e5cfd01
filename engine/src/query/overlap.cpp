// Mesh-mesh queries: collide (all intersecting triangle pairs), intersects (any pair, early exit) and
// self_intersections, on two wide BVHs traversed together (query/overlap_traversal.hpp). Scenes of any structure
// work: a scene that is not a BVH is given a temporary 8-wide BVH over the same mesh.
#include <algorithm>
#include <vector>

#include "build/executor.hpp"
#include "bvh/bvh_scene.hpp"
#include "query/overlap_connectivity.hpp"
#include "query/overlap_leaves.hpp"
#include "query/overlap_plane_filter.hpp"
#include "meshquery/geometry.hpp"
#include "query/overlap_traversal.hpp"

namespace mq {

namespace {

using detail::BvhScene;
using detail::ChildRef;
using detail::SubtreePair;
using detail::TreePair;
using detail::TriangleBlock;
using detail::WideNode;

/// A scene's BVH (the scene's own, or a temporary one built over its mesh).
struct BvhOf {
  Scene holder;  // keeps a temporary BVH alive
  const BvhScene<4>* w4 = nullptr;
  const BvhScene<8>* w8 = nullptr;
};

BvhOf bvh_of(const Scene& s, int threads) {
  BvhOf out{s};
  out.w4 = dynamic_cast<const BvhScene<4>*>(&s.impl());
  out.w8 = dynamic_cast<const BvhScene<8>*>(&s.impl());
  if (out.w4 == nullptr && out.w8 == nullptr) {
    out.holder = Scene::build(s.mesh(), BuildOptions{.structure = Structure::bvh, .width = 8, .threads = threads});
    out.w8 = dynamic_cast<const BvhScene<8>*>(&out.holder.impl());
  }
  return out;
}

bool is_identity(const Transform& t) {
  const Transform id;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c)
      if (!(t.m[r][c] == id.m[r][c])) return false;
  return true;
}

template <int W>
Aabb root_box(const WideNode<W>& n) {
  Aabb box;
  for (int i = 0; i < W; ++i)
    if (!ChildRef::is_empty(n.child[i])) box.grow(detail::child_box(n, i));
  return box;
}

/// B's triangle blocks mapped into A's frame with Transform::apply_point (the same rounding a brute-force
/// oracle applying the transform to B's vertices gets).
template <int W>
std::vector<TriangleBlock<W>> transform_blocks(std::span<const TriangleBlock<W>> blocks, const Transform& t) {
  std::vector<TriangleBlock<W>> out(blocks.begin(), blocks.end());
  for (TriangleBlock<W>& b : out) {
    float* xs[3] = {b.v0_x, b.v1_x, b.v2_x};
    float* ys[3] = {b.v0_y, b.v1_y, b.v2_y};
    float* zs[3] = {b.v0_z, b.v1_z, b.v2_z};
    for (int k = 0; k < 3; ++k)
      for (int i = 0; i < W; ++i) {
        const Vec3 p = t.apply_point({xs[k][i], ys[k][i], zs[k][i]});
        xs[k][i] = p.x, ys[k][i] = p.y, zs[k][i] = p.z;
      }
  }
  return out;
}

void sort_unique(std::vector<PrimPair>& pairs) {
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
}

/// Two BVHs made ready for traversal: B's blocks mapped into A's frame, the root pair with both boxes in A's frame.
template <int WA, int WB>
struct PreparedPair {
  std::span<const TriangleBlock<WA>> a_blocks;
  std::vector<TriangleBlock<WB>> moved;  // B's blocks, transformed (empty for the identity)
  std::span<const TriangleBlock<WB>> b_blocks;
  TreePair<WA, WB> trees;
  SubtreePair root;
  bool empty = true;

  PreparedPair(const BvhScene<WA>& a, const BvhScene<WB>& b, const Transform& b_to_a) {
    const auto& aa = a.arrays();
    const auto& ba = b.arrays();
    a_blocks = aa.blocks;
    b_blocks = ba.blocks;
    if (aa.nodes.empty() || ba.nodes.empty()) return;
    empty = false;
    const bool identity = is_identity(b_to_a);
    trees = TreePair<WA, WB>{aa.nodes, ba.nodes, identity ? nullptr : &b_to_a};
    Aabb box_b = root_box(ba.nodes[0]);
    if (!identity) {
      moved = transform_blocks<WB>(ba.blocks, b_to_a);
      b_blocks = moved;
      detail::WideBoxes<WB> m;  // B's root box, mapped with the same conservative rule as its children
      const WideNode<WB>& r = ba.nodes[0];
      detail::transform_boxes<WB>(r.lo_x, r.lo_y, r.lo_z, r.hi_x, r.hi_y, r.hi_z, b_to_a, m);
      box_b = Aabb{};
      for (int i = 0; i < WB; ++i)
        if (!ChildRef::is_empty(r.child[i]))
          box_b.grow(Aabb{{m.lo_x[i], m.lo_y[i], m.lo_z[i]}, {m.hi_x[i], m.hi_y[i], m.hi_z[i]}});
    }
    root = SubtreePair{ChildRef::make_inner(0), ChildRef::make_inner(0), root_box(aa.nodes[0]), box_b};
  }

  /// Traverses from `start`; emit(prim_a, prim_b) for every pair passing test; stops when emit returns true.
  template <bool Self, class Test, class Emit>
  bool run(const SubtreePair& start, Test&& test, Emit&& emit) const {
    return detail::traverse_pairs<WA, WB, Self>(trees, start, [&](std::uint32_t ra, std::uint32_t rb) {
      return detail::intersect_leaves<WA, WB>(a_blocks, ra, b_blocks, rb, Self && ra == rb, test, emit);
    });
  }
};

struct PushTo {
  std::vector<SubtreePair>& v;
  void push(const SubtreePair& p) { v.push_back(p); }
};

/// All pairs passing `test` (self mode: each unordered pair once, as (min, max)), sorted and unique. With more
/// than one thread the top of the traversal is expanded breadth-first into independent subtree pairs that TBB
/// tasks traverse into their own lists; the sorted result does not depend on the thread count.
template <bool Self, int WA, int WB, class Test>
std::vector<PrimPair> collect_pairs(const BvhScene<WA>& a, const BvhScene<WB>& b, const Transform& b_to_a,
                                    Test&& test, int threads) {
  const PreparedPair<WA, WB> prep(a, b, b_to_a);
  std::vector<PrimPair> pairs;
  if (prep.empty) return pairs;
  const auto emit_into = [](std::vector<PrimPair>& out) {
    return [&out](std::uint32_t pa, std::uint32_t pb) {
      out.push_back(Self ? PrimPair{std::min(pa, pb), std::max(pa, pb)} : PrimPair{pa, pb});
      return false;
    };
  };
  if (detail::resolve_threads(threads) == 1) {
    prep.template run<Self>(prep.root, test, emit_into(pairs));
  } else {
    std::vector<SubtreePair> front{prep.root}, next;
    for (bool grew = true; grew && front.size() < 256;) {
      grew = false;
      next.clear();
      PushTo out{next};
      for (const SubtreePair& e : front) {
        if (ChildRef::is_leaf(e.a) && ChildRef::is_leaf(e.b)) {
          next.push_back(e);
        } else {
          detail::expand_pair<WA, WB, Self>(prep.trees, e, out);
          grew = true;
        }
      }
      front.swap(next);
    }
    std::vector<std::vector<PrimPair>> parts(front.size());
    detail::with_threads(threads, [&] {
      detail::parallel_for(front.size(), 1, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) prep.template run<Self>(front[i], test, emit_into(parts[i]));
      });
    });
    for (const auto& part : parts) pairs.insert(pairs.end(), part.begin(), part.end());
  }
  sort_unique(pairs);
  return pairs;
}

/// Calls fn(a_bvh, b_bvh) with the concrete widths.
template <class Fn>
decltype(auto) with_widths(const BvhOf& a, const BvhOf& b, Fn&& fn) {
  if (a.w4 && b.w4) return fn(*a.w4, *b.w4);
  if (a.w4) return fn(*a.w4, *b.w8);
  if (b.w4) return fn(*a.w8, *b.w4);
  return fn(*a.w8, *b.w8);
}

/// The exact triangle-triangle test (touching counts), behind the proven plane-side rejection
/// (query/overlap_plane_filter.hpp) that answers most box-overlapping pairs without an exact predicate.
bool plain_test(std::uint32_t, std::uint32_t, const Triangle& ta, const Triangle& tb) {
  if (detail::plane_separated(ta, tb)) return false;
  return triangles_intersect(ta.v0, ta.v1, ta.v2, tb.v0, tb.v1, tb.v2);
}

}  // namespace

std::vector<PrimPair> collide(const Scene& a, const Scene& b, const Transform& b_to_a, const QueryOptions& options) {
  const BvhOf ta = bvh_of(a, options.threads), tb = bvh_of(b, options.threads);
  return with_widths(ta, tb, [&](const auto& x, const auto& y) {
    return collect_pairs<false>(x, y, b_to_a, plain_test, options.threads);
  });
}

bool intersects(const Scene& a, const Scene& b, const Transform& b_to_a) {
  const BvhOf ta = bvh_of(a, 0), tb = bvh_of(b, 0);
  return with_widths(ta, tb, [&](const auto& x, const auto& y) {
    const PreparedPair prep(x, y, b_to_a);
    return !prep.empty &&
           prep.template run<false>(prep.root, plain_test, [](std::uint32_t, std::uint32_t) { return true; });
  });
}

std::vector<PrimPair> self_intersections(const Scene& scene, const QueryOptions& options) {
  const BvhOf t = bvh_of(scene, options.threads);
  const Mesh& mesh = scene.mesh();
  const std::vector<std::uint8_t> degenerate = detail::degenerate_triangles(mesh);
  const auto self_test = [&](std::uint32_t pa, std::uint32_t pb, const Triangle&, const Triangle&) {
    // (reads the corners with the connectivity, to see which vertices the two share)
    return pa != pb && detail::meets_beyond_shared(mesh, degenerate, pa, pb);
  };
  if (t.w4) return collect_pairs<true>(*t.w4, *t.w4, Transform{}, self_test, options.threads);
  return collect_pairs<true>(*t.w8, *t.w8, Transform{}, self_test, options.threads);
}

}  // namespace mq
