#pragma once
// Sequential vs parallel execution, so builders and batch queries never see the thread library directly.
// This is the only header that includes TBB.
#include <algorithm>
#include <cstddef>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/task_arena.h>

namespace mq::detail {

/// Number of worker threads for a user setting: 0 means all hardware threads; otherwise clamped to >= 1.
inline int resolve_threads(int threads) {
  if (threads > 0) return threads;
  return std::max(1, static_cast<int>(tbb::this_task_arena::max_concurrency()));
}

/// The process-wide arena of `threads` workers, created on first use and kept: creating an arena per call costs
/// more than a small batch query, and TBB's arena set-up is not safe to repeat after it failed to allocate.
inline tbb::task_arena& arena_for(int threads) {
  static std::mutex mutex;
  static std::map<int, std::unique_ptr<tbb::task_arena>> arenas;
  const std::lock_guard<std::mutex> lock(mutex);
  std::unique_ptr<tbb::task_arena>& arena = arenas[threads];
  if (!arena) {
    auto created = std::make_unique<tbb::task_arena>(threads);
    created->initialize();
    arena = std::move(created);
  }
  return *arena;
}

/// Runs `fn()` inside an arena of `threads` workers (0 = all), so nested parallel_* calls use at most that many.
template <class Fn>
decltype(auto) with_threads(int threads, Fn&& fn) {
  return arena_for(resolve_threads(threads)).execute(std::forward<Fn>(fn));
}

/// Calls body(begin, end) over disjoint chunks covering [0, n), in parallel, chunks of at least `grain` items.
/// The chunking does not affect results as long as body writes only to its own items.
template <class Body>
void parallel_for(std::size_t n, std::size_t grain, Body&& body) {
  if (n == 0) return;
  if (n <= grain) {
    body(std::size_t{0}, n);
    return;
  }
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, std::max<std::size_t>(1, grain)),
                    [&](const tbb::blocked_range<std::size_t>& r) { body(r.begin(), r.end()); });
}

/// Runs a() and b() possibly in parallel.
template <class A, class B>
void parallel_invoke(A&& a, B&& b) {
  tbb::parallel_invoke(std::forward<A>(a), std::forward<B>(b));
}

}  // namespace mq::detail
