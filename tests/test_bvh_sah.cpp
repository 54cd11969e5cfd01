// The binned-SAH kernels against plain scalar references: bucket contents, the plane sweep (cost, axis, plane,
// sides), the two-pass partition (the exact order a sequential Hoare partition gives) and, for ranges planned from a
// sample (sah_bins.hpp, bin_stride), strided binning and the exact child boxes the partition then computes.
#include <doctest/doctest.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <vector>

#include "build/binned_sah.hpp"
#include "build/prim_refs.hpp"
#include "build/sah_bins.hpp"
#include "support/scenes.hpp"

using namespace mq;
using namespace mq::detail;

namespace {

/// Scalar buckets: BuildBox per axis and bucket, grown one reference at a time with Binner::bin.
struct RefBins {
  BuildBox box[3][max_bins];
  std::uint32_t count[3][max_bins] = {};
};

RefBins reference_bins(const std::vector<PrimRef>& refs, const Binner& binner) {
  RefBins b;
  for (const PrimRef& r : refs)
    for (int a = 0; a < 3; ++a) {
      const int k = binner.bin(r, a);
      b.box[a][k].grow(r.box);
      ++b.count[a][k];
    }
  return b;
}

/// The sweep written the plain way: every plane with references on both sides, cost in double from areas in float
/// (or double), or all in float (FloatCosts), strict improvement (ties keep the earlier axis and plane).
template <class T>
bool reference_sweep(const RefBins& b, const Binner& binner, double ci, int bw, double& best_cost, int& axis, int& bin,
                     BuildBox& left, BuildBox& right) {
  auto blocks = [bw](std::uint32_t n) { return double((n + bw - 1) / bw); };
  auto area = [](const BuildBox& x) -> double {
    if constexpr (std::is_same_v<T, double>) return x.half_area();
    else return x.half_area_float();
  };
  auto cost_of = [&](const BuildBox& l, std::uint32_t nl, const BuildBox& r, std::uint32_t nr) -> double {
    if constexpr (std::is_same_v<T, FloatCosts>) {
      const float al = l.half_area_float(), ar = r.half_area_float();
      const float bl = float((nl + bw - 1) / bw), br = float((nr + bw - 1) / bw);
      const float sum = al * bl + ar * br;  // -ffp-contract=off: rounded after every operation, like the kernel
      return double(float(ci) * sum);
    } else {
      return ci * (area(l) * blocks(nl) + area(r) * blocks(nr));
    }
  };
  bool found = false;
  for (int a = 0; a < 3; ++a) {
    if (binner.scale[a] == 0.0f) continue;
    for (int k = 0; k + 1 < binner.bins; ++k) {
      if (b.count[a][k] == 0) continue;  // the same sides as the plane before: that one wins the tie
      BuildBox l, r;
      std::uint32_t nl = 0, nr = 0;
      for (int q = 0; q < binner.bins; ++q) {
        if (b.count[a][q] == 0) continue;
        (q <= k ? l : r).grow(b.box[a][q]);
        (q <= k ? nl : nr) += b.count[a][q];
      }
      if (nl == 0 || nr == 0) continue;
      const double cost = cost_of(l, nl, r, nr);
      if (cost < best_cost) {
        best_cost = cost, axis = a, bin = k, left = l, right = r;
        found = true;
      }
    }
  }
  return found;
}

bool same_xyz(const BuildBox& x, const BuildBox& y) {
  for (int k = 0; k < 3; ++k)
    if (!(x.lo[k] == y.lo[k] && x.hi[k] == y.hi[k])) return false;
  return true;
}

std::vector<PrimRef> refs_of(const Mesh& mesh, BuildBox& box, BuildBox& cbox) {
  PrimRefs p = compute_prim_refs(mesh);
  box = p.bounds;
  cbox = p.centroid_bounds;
  return {p.refs.begin(), p.refs.end()};
}

/// The triangles of a, then those of b (ids in that order).
Mesh joined(const Mesh& a, const Mesh& b) {
  std::vector<Vec3> p(a.positions().begin(), a.positions().end());
  p.insert(p.end(), b.positions().begin(), b.positions().end());
  std::vector<std::uint32_t> idx(a.indices().begin(), a.indices().end());
  for (std::uint32_t i : b.indices()) idx.push_back(i + static_cast<std::uint32_t>(a.vertex_count()));
  return Mesh::from_indexed(p, idx);
}

std::vector<Mesh> sah_meshes() {
  std::vector<Mesh> m;
  for (std::size_t n : {2, 7, 63, 64, 65, 200, 1000, 5000}) m.push_back(test::random_soup(n * 31 + 1, n));
  m.push_back(test::random_soup(5, 20000));  // >= sampled_bin_threshold: planned from a sample
  m.push_back(test::random_soup(9, 70000, 1.0f, {}, 0.02f));  // >= 65536: the parallel bin / classify paths
  // A far cluster first: the root puts it on the right, so every right-goer sits in the first front chunks and
  // pairs with left-goers at the very back (the chunked swap's partners start mid-chunk, far from their own).
  m.push_back(joined(test::random_soup(12, 700, 1.0f, {40.0f, 0, 0}), test::random_soup(11, 9000)));
  m.push_back(test::duplicates(300));
  m.push_back(test::slivers(4, 2000));
  m.push_back(test::subdivide(test::grid(3, 3, 1e-3f, {1e5f, 0, 0}), 3));  // coplanar, offset
  return m;
}

}  // namespace

TEST_CASE("binned sah: buckets and sweep equal the scalar reference") {
  for (const Mesh& mesh : sah_meshes()) {
    BuildBox box, cbox;
    const std::vector<PrimRef> refs = refs_of(mesh, box, cbox);
    for (int bins : {2, 5, 16, 32})
      for (int bw : {1, 4, 8}) {
        CAPTURE(refs.size());
        CAPTURE(bins);
        CAPTURE(bw);
        const Binner binner(cbox, bins);
        Bins got;
        bin_refs(refs.data(), refs.size(), 1, binner, got);
        const RefBins want = reference_bins(refs, binner);
        for (std::size_t stride : {std::size_t{3}, std::size_t{64}}) {  // sampled binning: every stride-th reference
          std::vector<PrimRef> sample;
          for (std::size_t q = 0; q + stride <= refs.size(); q += stride) sample.push_back(refs[q]);
          Bins strided;
          bin_refs(refs.data(), refs.size() / stride, stride, binner, strided);
          const RefBins want_sample = reference_bins(sample, binner);
          for (int a = 0; a < 3; ++a)
            for (int k = 0; k < bins; ++k) {
              REQUIRE(strided.count[a][k] == want_sample.count[a][k]);
              if (want_sample.count[a][k] != 0)
                REQUIRE(same_xyz(from_neg_box(strided.box[a][k]), want_sample.box[a][k]));
            }
        }
        for (int a = 0; a < 3; ++a)
          for (int k = 0; k < bins; ++k) {
            REQUIRE(got.count[a][k] == want.count[a][k]);
            if (want.count[a][k] != 0) REQUIRE(same_xyz(from_neg_box(got.box[a][k]), want.box[a][k]));
          }
        const bool splittable[3] = {binner.scale[0] != 0.0f, binner.scale[1] != 0.0f, binner.scale[2] != 0.0f};
        int shift = 0;
        while ((1 << shift) < bw) ++shift;
        double got_cost = std::numeric_limits<double>::infinity(), want_cost = got_cost;
        Split split;
        alignas(32) float l[8], r[8];
        int axis = -1, bin = -1;
        BuildBox wl, wr;
        const bool got_found = sweep<float>(got, splittable, bins, 1.0, shift, got_cost, split, l, r);
        const bool want_found = reference_sweep<float>(want, binner, 1.0, bw, want_cost, axis, bin, wl, wr);
        REQUIRE(got_found == want_found);
        if (!got_found) continue;
        CHECK(got_cost == want_cost);
        CHECK(split.axis == axis);
        CHECK(split.bin == bin);
        CHECK(same_xyz(from_neg_box(l), wl));
        CHECK(same_xyz(from_neg_box(r), wr));
        double got_d = std::numeric_limits<double>::infinity(), want_d = got_d;
        sweep<double>(got, splittable, bins, 2.0, shift, got_d, split, l, r);
        reference_sweep<double>(want, binner, 2.0, bw, want_d, axis, bin, wl, wr);
        CHECK(got_d == want_d);
        CHECK(split.axis == axis);
        CHECK(split.bin == bin);
        // Float costs (the build's common path, see float_costs_fit), eight planes per vector.
        REQUIRE(float_costs_fit(box, refs.size(), 3.0));
        double got_f = std::numeric_limits<double>::infinity(), want_f = got_f;
        const bool got_ffound = sweep<FloatCosts>(got, splittable, bins, 3.0, shift, got_f, split, l, r);
        const bool want_ffound = reference_sweep<FloatCosts>(want, binner, 3.0, bw, want_f, axis, bin, wl, wr);
        REQUIRE(got_ffound == want_ffound);
        CHECK(got_f == want_f);
        CHECK(split.axis == axis);
        CHECK(split.bin == bin);
        CHECK(same_xyz(from_neg_box(l), wl));
        CHECK(same_xyz(from_neg_box(r), wr));
      }
  }
}

TEST_CASE("binned sah: partition gives the sequential Hoare order") {
  for (const Mesh& mesh : sah_meshes()) {
    BuildBox box, cbox;
    std::vector<PrimRef> refs = refs_of(mesh, box, cbox);
    CAPTURE(refs.size());
    SahParams params;
    params.max_leaf_size = 1;
    const BinnedSah sah(refs.data(), params);
    BuildRange root;
    root.end = refs.size();
    root.box = box;
    root.cbox = cbox;
    sah.plan(root);
    if (root.split.kind != Split::sah) continue;
    // Reference: Hoare's two-sided scan on a copy, by the bucket of the split axis.
    std::vector<PrimRef> want = refs;
    const Binner binner(cbox, params.bins);
    auto left_of = [&](const PrimRef& x) { return binner.bin(x, root.split.axis) <= root.split.bin; };
    std::size_t i = 0, j = want.size();
    for (;;) {
      while (i < j && left_of(want[i])) ++i;
      while (i < j && !left_of(want[j - 1])) --j;
      if (i >= j) break;
      std::swap(want[i++], want[--j]);
    }
    BuildBox lc, rc, lb, rb;
    for (std::size_t q = 0; q < want.size(); ++q) {
      const float c[4] = {want[q].centroid(0), want[q].centroid(1), want[q].centroid(2), 0.0f};
      (q < i ? lc : rc).grow_point(c);
      (q < i ? lb : rb).grow(want[q].box);
    }
    // Ranges from sampled_bin_threshold up are planned from a sample; the plane still has references on both sides.
    CHECK(root.split.exact_boxes == (refs.size() < sampled_bin_threshold));
    CHECK(i > 0);
    CHECK(i < want.size());
    BuildRange left, right;
    sah.split(root, left, right);
    CHECK(left.end == i);
    CHECK(right.begin == i);
    CHECK(std::memcmp(refs.data(), want.data(), refs.size() * sizeof(PrimRef)) == 0);
    CHECK(same_xyz(left.cbox, lc));
    CHECK(same_xyz(right.cbox, rc));
    CHECK(same_xyz(left.box, lb));  // exact, whether from the buckets or (sampled) from the partition
    CHECK(same_xyz(right.box, rb));
  }
}
