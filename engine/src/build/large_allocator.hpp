#pragma once
// An allocator for the builder's big arrays: default-initialises (no zero fill of trivial types, so untouched
// pages cost nothing) and backs allocations of 2 MiB or more with transparent huge pages where Linux offers them
// (madvise), which removes most page-fault time from a build.
#include <cstddef>
#include <cstdlib>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace mq::detail {

template <class T>
struct LargeAllocator {
  using value_type = T;
  static constexpr std::size_t huge_page = std::size_t{2} << 20;

  LargeAllocator() = default;
  template <class U>
  LargeAllocator(const LargeAllocator<U>&) {}

  T* allocate(std::size_t n) {
    const std::size_t bytes = n * sizeof(T);
    if (n > std::size_t(-1) / sizeof(T)) throw std::bad_alloc();
    if (bytes < huge_page) return static_cast<T*>(::operator new(bytes, std::align_val_t(alignof(T))));
    const std::size_t rounded = (bytes + huge_page - 1) / huge_page * huge_page;
    void* p = std::aligned_alloc(huge_page, rounded);
    if (!p) throw std::bad_alloc();
#if defined(MADV_HUGEPAGE)
    madvise(p, rounded, MADV_HUGEPAGE);  // a hint; failure is harmless
#endif
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t n) {
    if (n * sizeof(T) < huge_page)
      ::operator delete(p, std::align_val_t(alignof(T)));
    else
      std::free(p);
  }
  /// Default-initialisation: `resize(n)` leaves trivial elements unwritten, and so it does trivially copyable
  /// aggregates (implicit-lifetime types) whose members have default initialisers (a PrimRef's empty box): their
  /// every element is written by the builder before it is read, and skipping the fill saves a pass over memory.
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    if constexpr (sizeof...(Args) == 0) {
      if constexpr (!(std::is_aggregate_v<U> && std::is_trivially_copyable_v<U> &&
                      std::is_trivially_destructible_v<U>))
        ::new (static_cast<void*>(p)) U;
    } else
      ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
  template <class U>
  bool operator==(const LargeAllocator<U>&) const { return true; }
};

template <class T>
using LargeVector = std::vector<T, LargeAllocator<T>>;

}  // namespace mq::detail
