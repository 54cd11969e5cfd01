#pragma once
// A traversal stack with inline storage that spills to the heap only for unusually deep trees, so traversals
// never overflow and never allocate in the common case.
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

}  // namespace mq::detail
