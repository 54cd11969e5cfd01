// Oriented bounds of the child slots (query/closest_frames.hpp): per slot, one pass over the triangles under it for
// the mean normal and the vertex moments, then the frame, then one pass for the extents along its axes.
// O(triangles x depth) in all (bvh8, one thread, CPU: sphere20k 1.3 ms, armadillo 3.7 ms, armadillo_s2 63 ms).
#include "query/closest_frames.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <new>

#include "build/executor.hpp"
#include "bvh/bvh_scene.hpp"
#include "math/dvec3.hpp"
#include "simd/vfloat.hpp"

namespace mq::detail {

namespace {

/// Appends the indices of the leaf blocks under child reference `ref` to `out` (depth first, a fixed order), using
/// `stack` as scratch.
template <int W>
void blocks_under(std::span<const WideNode<W>> nodes, std::uint32_t ref, std::vector<std::uint32_t>& stack,
                  std::vector<std::uint32_t>& out) {
  stack.assign(1, ref);
  while (!stack.empty()) {
    const std::uint32_t r = stack.back();
    stack.pop_back();
    if (ChildRef::is_empty(r)) continue;
    if (ChildRef::is_leaf(r)) {
      for (std::uint32_t k = 0; k < ChildRef::block_count(r); ++k) out.push_back(ChildRef::first_block(r) + k);
    } else {
      const WideNode<W>& n = nodes[ChildRef::node_index(r)];
      for (int i = W - 1; i >= 0; --i) stack.push_back(n.child[i]);
    }
  }
}

DVec3 unit(DVec3 v) { return v * (1.0 / std::sqrt(dot(v, v))); }

/// The frame of a set of triangles: axis 0 along `area_normal` (any axis when it is zero), axes 1 and 2 along the
/// principal directions across it of the vertices (about any origin: count n, sum s, sum of outer products m).
void make_axes(DVec3 area_normal, double n, DVec3 s, const double (&m)[3][3], DVec3 (&axes)[3]) {
  const DVec3 a0 = dot(area_normal, area_normal) > 0.0 ? unit(area_normal) : DVec3{0, 0, 1};
  // Any unit vector across a0, then rotate it in the plane to the principal direction.
  const DVec3 seed = std::fabs(a0.x) < 0.9 ? DVec3{1, 0, 0} : DVec3{0, 1, 0};
  const DVec3 t0 = unit(seed - a0 * dot(a0, seed));
  const DVec3 t1 = cross(a0, t0);
  // Covariance of the vertices projected on (t0, t1): C = m / n - c c^T with c = s / n.
  auto cov = [&](DVec3 u, DVec3 v) {
    const double um[3] = {u.x, u.y, u.z}, vm[3] = {v.x, v.y, v.z};
    double q = 0.0;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) q += um[i] * m[i][j] * vm[j];
    return q / n - dot(u, s) * dot(v, s) / (n * n);
  };
  const double angle = 0.5 * std::atan2(2.0 * cov(t0, t1), cov(t0, t0) - cov(t1, t1));
  const DVec3 a1 = unit(t0 * std::cos(angle) + t1 * std::sin(angle));
  axes[0] = a0;
  axes[1] = a1;
  axes[2] = cross(a0, a1);
}

/// Block indices begin, begin + 1, ..., end - 1 (an `Under` for slot_frame).
struct BlockRange {
  std::uint32_t begin = 0, end = 0;
  std::size_t size() const { return end - begin; }
  bool empty() const { return end == begin; }
  std::uint32_t operator[](std::size_t j) const { return begin + std::uint32_t(j); }
};

/// Frame and bounds of child slot `lane` of `out` from the blocks `under` the slot (any superset of them is valid:
/// the bounds stay conservative, only looser). Padding lanes are included as they are (copies of lane 0 of their
/// block): harmless for the bounds, and the loops stay branch-free.
template <int W, class Under>
void slot_frame(std::span<const TriangleBlock<W>> blocks, const Under& under, int lane, ChildFrames<W>& out) {
  constexpr float inf = std::numeric_limits<float>::infinity();
  if (under.empty()) {
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 3; ++c) out.ax[k][c][lane] = 0.0f;
    for (int k = 0; k < 5; ++k) {
      out.lo[k][lane] = -inf;
      out.hi[k][lane] = inf;
    }
    return;
  }
  // Pass 1: area-weighted normal and vertex moments (they only choose the axes, never affect the bounds' validity),
  // in float SIMD over the lanes, about the slot's first corner (a small cluster far from the origin would lose its
  // covariance to cancellation), flushed to double every 64 blocks so that big slots keep their precision.
  using V = simd::vfloat<W>;
  using simd::load;
  const TriangleBlock<W>& first = blocks[under[0]];
  const float ox = first.v0_x[0], oy = first.v0_y[0], oz = first.v0_z[0];
  constexpr int kSums = 12;  // n (3), s (3), m (xx yy zz xy xz yz)
  double total[kSums] = {};
  for (std::size_t begin = 0; begin < under.size(); begin += 64) {
    V acc[kSums];
    for (V& a : acc) a = V(0.0f);
    for (std::size_t j = begin; j < std::min(under.size(), begin + 64); ++j) {
      const TriangleBlock<W>& b = blocks[under[j]];
      const V ax = load<W>(b.v0_x) - V(ox), ay = load<W>(b.v0_y) - V(oy), az = load<W>(b.v0_z) - V(oz);
      const V bx = load<W>(b.v1_x) - V(ox), by = load<W>(b.v1_y) - V(oy), bz = load<W>(b.v1_z) - V(oz);
      const V cx = load<W>(b.v2_x) - V(ox), cy = load<W>(b.v2_y) - V(oy), cz = load<W>(b.v2_z) - V(oz);
      const V ux = bx - ax, uy = by - ay, uz = bz - az, vx = cx - ax, vy = cy - ay, vz = cz - az;
      acc[0] = acc[0] + (uy * vz - uz * vy), acc[1] = acc[1] + (uz * vx - ux * vz), acc[2] = acc[2] + (ux * vy - uy * vx);
      acc[3] = acc[3] + (ax + bx + cx), acc[4] = acc[4] + (ay + by + cy), acc[5] = acc[5] + (az + bz + cz);
      acc[6] = acc[6] + (ax * ax + bx * bx + cx * cx), acc[7] = acc[7] + (ay * ay + by * by + cy * cy);
      acc[8] = acc[8] + (az * az + bz * bz + cz * cz), acc[9] = acc[9] + (ax * ay + bx * by + cx * cy);
      acc[10] = acc[10] + (ax * az + bx * bz + cx * cz), acc[11] = acc[11] + (ay * az + by * bz + cy * cz);
    }
    alignas(64) float lanes[W];
    for (int q = 0; q < kSums; ++q) {
      simd::store<W>(lanes, acc[q]);
      for (int i = 0; i < W; ++i) total[q] += lanes[i];
    }
  }
  const double m[3][3] = {{total[6], total[9], total[10]}, {total[9], total[7], total[11]}, {total[10], total[11], total[8]}};
  DVec3 axes[3];
  make_axes({total[0], total[1], total[2]}, 3.0 * W * double(under.size()), {total[3], total[4], total[5]}, m, axes);
  // The stored (float) axes are the ones the query uses, so the bounds are taken along them.
  Vec3 fa[3];
  for (int k = 0; k < 3; ++k) {
    fa[k] = to_float(axes[k]);
    out.ax[k][0][lane] = fa[k].x, out.ax[k][1][lane] = fa[k].y, out.ax[k][2][lane] = fa[k].z;
  }
  // Pass 2: extents along each axis, in float SIMD, with the largest coordinate magnitude for the rounding bound:
  // each t = a.v is a sum of three rounded products, so |fl(t) - t| <= 3.01 u (|ax vx| + |ay vy| + |az vz|)
  // <= 3.01 u sqrt(3) max|v_i| (|a| <= 1 + u), u = 2^-24. The bounds are widened by 8 u max|v_i|, then stepped out.
  V lo[5], hi[5], big(0.0f);
  for (int k = 0; k < 5; ++k) lo[k] = V(inf), hi[k] = V(-inf);
  for (std::size_t j = 0; j < under.size(); ++j) {
    const TriangleBlock<W>& b = blocks[under[j]];
    const V xs[3] = {load<W>(b.v0_x), load<W>(b.v1_x), load<W>(b.v2_x)};
    const V ys[3] = {load<W>(b.v0_y), load<W>(b.v1_y), load<W>(b.v2_y)};
    const V zs[3] = {load<W>(b.v0_z), load<W>(b.v1_z), load<W>(b.v2_z)};
    for (int c = 0; c < 3; ++c) {
      big = simd::max<W>(big, simd::max<W>(simd::abs<W>(xs[c]), simd::max<W>(simd::abs<W>(ys[c]), simd::abs<W>(zs[c]))));
      V t[5];
      for (int k = 0; k < 3; ++k) t[k] = V(fa[k].x) * xs[c] + V(fa[k].y) * ys[c] + V(fa[k].z) * zs[c];
      t[3] = (t[1] + t[2]) * V(frame_turn);  // as point_frames_distance2 forms them
      t[4] = (t[2] - t[1]) * V(frame_turn);
      for (int k = 0; k < 5; ++k) {
        lo[k] = simd::min<W>(lo[k], t[k]);
        hi[k] = simd::max<W>(hi[k], t[k]);
      }
    }
  }
  // The turned axes' t = fl(fl(t1) +- fl(t2)) r: |fl(t) - t| <= r (5.22 + 5.22 + 3.47) u + 2.45 u < 12.3 u in units of
  // max|v_i| (the errors of axes 1 and 2, the sum's and the product's rounding), so they are widened by 16 u.
  const double unit = 0x1p-24 * double(simd::reduce_max<W>(big));
  for (int k = 0; k < 5; ++k) {
    const double widen = (k < 3 ? 8.0 : 16.0) * unit;
    out.lo[k][lane] = std::nextafter(float(double(simd::reduce_min<W>(lo[k])) - widen), -inf);
    out.hi[k][lane] = std::nextafter(float(double(simd::reduce_max<W>(hi[k])) + widen), inf);
  }
}

/// Per child slot (nodes[n].child[i] at n * W + i): the smallest range of block indices holding every block under
/// it, and how many blocks that is with repeats. Children before parents: nodes in reverse depth-first preorder.
template <int W>
void slot_block_ranges(std::span<const WideNode<W>> nodes, std::vector<BlockRange>& range,
                       std::vector<std::uint64_t>& count) {
  range.assign(nodes.size() * W, BlockRange{});
  count.assign(nodes.size() * W, 0);
  std::vector<std::uint32_t> preorder, stack{0};
  while (!stack.empty()) {
    const std::uint32_t n = stack.back();
    stack.pop_back();
    preorder.push_back(n);
    for (int i = 0; i < W; ++i)
      if (ChildRef::is_inner(nodes[n].child[i])) stack.push_back(ChildRef::node_index(nodes[n].child[i]));
  }
  for (auto it = preorder.rbegin(); it != preorder.rend(); ++it) {
    const std::size_t n = *it;
    for (int i = 0; i < W; ++i) {
      const std::uint32_t r = nodes[n].child[i];
      BlockRange& out = range[n * W + i];
      std::uint64_t& c = count[n * W + i];
      if (ChildRef::is_empty(r)) continue;
      if (ChildRef::is_leaf(r)) {
        out = {ChildRef::first_block(r), ChildRef::first_block(r) + ChildRef::block_count(r)};
        c = ChildRef::block_count(r);
        continue;
      }
      const std::size_t child = ChildRef::node_index(r);
      bool any = false;
      for (int k = 0; k < W; ++k) {
        const std::uint64_t ck = count[child * W + k];
        if (ck == 0) continue;
        const BlockRange rk = range[child * W + k];
        out = any ? BlockRange{std::min(out.begin, rk.begin), std::max(out.end, rk.end)} : rk;
        any = true;
        c += ck;
      }
    }
  }
}

}  // namespace

template <int W>
ClosestFrames<W> compute_closest_frames(std::span<const WideNode<W>> nodes, std::span<const TriangleBlock<W>> blocks) {
  ClosestFrames<W> out;
  out.frames.resize(nodes.size());
  if (nodes.empty()) return out;
  // A builder lays the blocks out in leaf order, so the blocks under a slot are one contiguous range: read it
  // directly (armadillo: 40% of the time went to walking the subtrees). Where a (loaded) tree is laid out otherwise,
  // walk the subtree, unless its range is at most twice its block count: a superset is still conservative.
  std::vector<BlockRange> range;
  std::vector<std::uint64_t> count;
  slot_block_ranges<W>(nodes, range, count);
  // One node per task: nodes high in the tree cover many triangles, those near the leaves few.
  parallel_for(nodes.size(), 1, [&](std::size_t begin, std::size_t end) {
    std::vector<std::uint32_t> stack, under;
    for (std::size_t n = begin; n < end; ++n)
      for (int i = 0; i < W; ++i) {
        const BlockRange r = range[n * W + i];
        if (count[n * W + i] != 0 && r.size() <= 2 * count[n * W + i]) {
          slot_frame<W>(blocks, r, i, out.frames[n]);
          continue;
        }
        under.clear();
        blocks_under<W>(nodes, nodes[n].child[i], stack, under);
        slot_frame<W>(blocks, std::span<const std::uint32_t>(under), i, out.frames[n]);
      }
  });
  return out;
}

template <int W>
const ClosestFrames<W>* BvhScene<W>::closest_frames() const {
  std::call_once(frames_once_, [&] {
    // Out of memory: no frames (the traversal then culls on the axis-aligned boxes alone; same answers).
    try {
      frames_ = std::make_shared<const ClosestFrames<W>>(compute_closest_frames<W>(arrays_.nodes, arrays_.blocks));
    } catch (const std::bad_alloc&) {
      frames_.reset();
    }
  });
  return frames_ ? frames_.get() : nullptr;
}

template ClosestFrames<4> compute_closest_frames<4>(std::span<const WideNode<4>>, std::span<const TriangleBlock<4>>);
template ClosestFrames<8> compute_closest_frames<8>(std::span<const WideNode<8>>, std::span<const TriangleBlock<8>>);
template const ClosestFrames<4>* BvhScene<4>::closest_frames() const;
template const ClosestFrames<8>* BvhScene<8>::closest_frames() const;

}  // namespace mq::detail
