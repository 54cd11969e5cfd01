#pragma once
// Traversal stacks (and the best-first frontier) with inline storage that spill to the heap only for unusually deep
// trees, so traversals never overflow and never allocate in the common case.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "simd/vfloat.hpp"

namespace mq::detail {

template <class T, std::size_t N>
class SpillStack {
 public:
  bool empty() const { return size_ == 0; }
  void push(const T& t) {
    if (size_ < N) {
      inline_[size_++] = t;
    } else {
      heap_.push_back(t);
      ++size_;
    }
  }
  T pop() {
    --size_;
    if (size_ < N) return inline_[size_];
    T t = heap_.back();
    heap_.pop_back();
    return t;
  }

 private:
  T inline_[N];
  std::vector<T> heap_;
  std::size_t size_ = 0;
};

/// A contiguous stack that a traversal can write up to `Room` entries above the top of at once (then `advance`
/// over the ones it keeps): the near-to-far child placement of closest-point traversal stores every child of a
/// node by its rank without branching. Inline storage for N entries; deeper trees move it to the heap once.
template <class T, std::size_t N, std::size_t Room>
class SlotStack {
  static_assert(N >= Room);

 public:
  SlotStack() = default;
  SlotStack(const SlotStack&) = delete;
  SlotStack& operator=(const SlotStack&) = delete;

  bool empty() const { return size_ == 0; }
  T pop() { return data_[--size_]; }
  /// The first of `Room` writable entries above the top (valid until the next advance or slots call).
  T* slots() {
    if (size_ + Room > capacity_) grow();
    return data_ + size_;
  }
  /// Keeps the first k entries written through slots(). Precondition: k <= Room.
  void advance(std::size_t k) { size_ += k; }

 private:
  void grow() {
    std::vector<T> bigger(std::max(2 * capacity_, size_ + Room));
    std::copy(data_, data_ + size_, bigger.begin());
    heap_ = std::move(bigger);
    data_ = heap_.data();
    capacity_ = heap_.size();
  }

  T inline_[N];
  T* data_ = inline_;
  std::size_t size_ = 0;
  std::size_t capacity_ = N;
  std::vector<T> heap_;
};

/// The frontier of a best-first traversal as an unordered array scanned with SIMD on every pop: no heap, so no
/// data-dependent sift branches. Entries are (d2, ref) in two arrays; the slots past the end hold +inf, so a scan
/// reads whole vectors. Inline room for N entries (a multiple of W), moved to heap memory for unusually wide fronts.
template <int W, std::size_t N>
class ScanFrontier {
  static_assert(N % W == 0);

 public:
  ScanFrontier() { std::fill(d2_, d2_ + N, std::numeric_limits<float>::infinity()); }
  ScanFrontier(const ScanFrontier&) = delete;
  ScanFrontier& operator=(const ScanFrontier&) = delete;

  void push(float d2, std::uint32_t ref) {
    if (size_ == capacity_) grow();
    d2p_[size_] = d2;
    refp_[size_] = ref;
    ++size_;
  }
  /// The nearest entry's ref if its d2 is not above bound2 (then removed), else false (every entry is farther).
  bool pop_within(float bound2, std::uint32_t& ref) {
    using V = simd::vfloat<W>;
    if (size_ == 0) return false;
    const std::size_t n = (size_ + W - 1) / W * W;
    V m = simd::loadu<W>(d2p_);
    for (std::size_t k = W; k < n; k += W) m = simd::min<W>(m, simd::loadu<W>(d2p_ + k));
    const float best = simd::reduce_min<W>(m);
    if (best > bound2) return false;
    std::size_t at = 0;
    for (;; at += W) {
      const std::uint32_t eq = simd::movemask<W>(simd::loadu<W>(d2p_ + at) == V(best));
      if (eq != 0) {
        at += std::size_t(simd::first_bit(eq));
        break;
      }
    }
    ref = refp_[at];
    --size_;
    d2p_[at] = d2p_[size_], refp_[at] = refp_[size_];
    d2p_[size_] = std::numeric_limits<float>::infinity();
    return true;
  }

 private:
  void grow() {
    const std::size_t cap = 2 * capacity_;
    std::vector<float> d(cap, std::numeric_limits<float>::infinity());
    std::vector<std::uint32_t> r(cap);
    std::copy(d2p_, d2p_ + size_, d.begin());
    std::copy(refp_, refp_ + size_, r.begin());
    heap_d2_ = std::move(d), heap_ref_ = std::move(r);
    d2p_ = heap_d2_.data(), refp_ = heap_ref_.data();
    capacity_ = cap;
  }

  alignas(64) float d2_[N];
  std::uint32_t ref_[N];
  float* d2p_ = d2_;
  std::uint32_t* refp_ = ref_;
  std::size_t size_ = 0;
  std::size_t capacity_ = N;
  std::vector<float> heap_d2_;
  std::vector<std::uint32_t> heap_ref_;
};

}  // namespace mq::detail
