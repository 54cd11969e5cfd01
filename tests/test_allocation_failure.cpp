// A refused allocation during a build gives one clean error, leaks nothing (checked by LeakSanitizer in the
// ASan run) and leaves the engine usable. The test replaces the global operator new with one that can be told to
// fail the n-th allocation.
#include <doctest/doctest.h>

// Not in the ThreadSanitizer build: TSan must own operator new/delete (that run covers the concurrency tests only).
#ifndef __SANITIZE_THREAD__

#include <atomic>
#include <cstdlib>
#include <new>

#include "support/scenes.hpp"
#include "support/structures.hpp"

namespace {
// -1: disarmed. n >= 0: the allocation after n more successful ones fails (once).
std::atomic<long> g_fail_countdown{-1};

void* allocate(std::size_t size, std::size_t alignment) {
  long n = g_fail_countdown.load(std::memory_order_relaxed);
  while (n >= 0 && !g_fail_countdown.compare_exchange_weak(n, n - 1, std::memory_order_relaxed)) {
  }
  if (n == 0) throw std::bad_alloc();
  if (size == 0) size = 1;
  void* p = alignment <= alignof(std::max_align_t)
                ? std::malloc(size)
                : std::aligned_alloc(alignment, (size + alignment - 1) / alignment * alignment);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
}  // namespace

void* operator new(std::size_t size) { return allocate(size, 0); }
void* operator new[](std::size_t size) { return allocate(size, 0); }
void* operator new(std::size_t size, std::align_val_t a) { return allocate(size, static_cast<std::size_t>(a)); }
void* operator new[](std::size_t size, std::align_val_t a) { return allocate(size, static_cast<std::size_t>(a)); }
// The nothrow forms too: the standard library calls them directly (std::get_temporary_buffer, used by
// std::inplace_merge and std::stable_sort), and a sanitizer's own nothrow new would not pair with our free().
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  try { return allocate(size, 0); } catch (const std::bad_alloc&) { return nullptr; }
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  try { return allocate(size, 0); } catch (const std::bad_alloc&) { return nullptr; }
}
void* operator new(std::size_t size, std::align_val_t a, const std::nothrow_t&) noexcept {
  try { return allocate(size, static_cast<std::size_t>(a)); } catch (const std::bad_alloc&) { return nullptr; }
}
void* operator new[](std::size_t size, std::align_val_t a, const std::nothrow_t&) noexcept {
  try { return allocate(size, static_cast<std::size_t>(a)); } catch (const std::bad_alloc&) { return nullptr; }
}
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

using namespace mq;

TEST_CASE("allocation failure during a build: a clean error, then the engine still works") {
  const Mesh mesh = test::random_soup(77, 1000);
  const std::vector<Ray> rays = test::random_rays(78, 300, test::bounds(mesh));
  const Scene naive = Scene::build(mesh, {.structure = Structure::naive});
  for (const auto& config : test::all_structures()) {
    CAPTURE(config.name);
    BuildOptions options = config.options;
    options.threads = 1;
    (void)Scene::build(mesh, options);  // warm-up: the thread pool's own one-time set-up happens unarmed
    int failures = 0;
    bool built = false;
    // Fail allocation 0, 1, ..., 31, then every ~1.25x further, until a build no longer reaches the countdown:
    // early, middle and late failures without one build per allocation.
    for (long n = 0; !built; n = n < 32 ? n + 1 : n + n / 4) {
      g_fail_countdown.store(n);
      try {
        const Scene scene = Scene::build(mesh, options);
        built = g_fail_countdown.load() >= 0;  // the countdown never reached zero: nothing was refused
      } catch (const Error&) {
        ++failures;
      } catch (const std::bad_alloc&) {
        FAIL("std::bad_alloc escaped Scene::build instead of an mq::Error");
      }
      g_fail_countdown.store(-1);
    }
    MESSAGE(config.name << ": " << failures << " refused allocations, each a clean mq::Error");
    CHECK(built);
    CHECK(failures > 0);  // the hook really refused allocations inside the build
    const Scene scene = Scene::build(mesh, options);
    for (const Ray& r : rays) CHECK(scene.intersect(r).prim == naive.intersect(r).prim);
  }
}

#endif  // __SANITIZE_THREAD__
