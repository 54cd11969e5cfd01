#pragma once
// Traversal stacks with inline storage that spill to the heap only for unusually deep trees, so traversals never
// overflow and never allocate in the common case.
#include <algorithm>
#include <cstddef>
#include <vector>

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

}  // namespace mq::detail
