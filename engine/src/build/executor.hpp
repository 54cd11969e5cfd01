#pragma once
// Sequential vs parallel execution, so builders and batch queries never see the thread library directly.
// This is the only header that includes TBB.
//
// Two backends behind one API (resolve_threads, with_threads, parallel_for, parallel_invoke):
// - TBB (every normal build): task arenas, work stealing.
// - thread_executor.hpp (ThreadSanitizer builds, or when MQ_EXECUTOR_STD_THREAD is defined): plain std::thread
//   fork-join. Debian's libtbb is not TSan-instrumented, so under TBB TSan could not tell TBB's task hand-over
//   from a race; on std::thread it sees every hand-over and checks meshquery's own parallel code for real.
// Both honour the same contract: body(begin, end) gets disjoint chunks covering [0, n) in unspecified order and
// grouping, none split below `grain` (each holds at least grain / 2 items; n <= grain runs as one inline call),
// and an exception from a body reaches the caller after all work stopped. Callers write only to their own items, so results never depend on the backend or chunking.
#include <algorithm>
#include <cstddef>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <utility>

#if !defined(MQ_EXECUTOR_STD_THREAD) && defined(__SANITIZE_THREAD__)  // GCC's TSan macro
#define MQ_EXECUTOR_STD_THREAD 1
#endif
#if !defined(MQ_EXECUTOR_STD_THREAD) && defined(__has_feature)
#if __has_feature(thread_sanitizer)  // clang's
#define MQ_EXECUTOR_STD_THREAD 1
#endif
#endif

#ifdef MQ_EXECUTOR_STD_THREAD
#include "build/thread_executor.hpp"
#else
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/task_arena.h>
#endif

namespace mq::detail {

#ifdef MQ_EXECUTOR_STD_THREAD

using thread_executor::parallel_for;
using thread_executor::parallel_invoke;
using thread_executor::resolve_threads;
using thread_executor::with_threads;

#else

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

/// Calls body(begin, end) over disjoint chunks covering [0, n), in parallel, chunks not split below `grain` items.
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

#endif

}  // namespace mq::detail
