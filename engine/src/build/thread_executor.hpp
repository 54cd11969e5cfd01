#pragma once
// A small fork-join executor on plain std::thread: the backend of executor.hpp in ThreadSanitizer builds.
//
// Why: Debian's libtbb is not built with TSan, so TSan cannot see how TBB hands a task to a worker and reports
// false races on every batch query and parallel build. On std::thread, every hand-over is a thread start or a
// join, or an atomic in this file, all of which TSan understands: a TSan build then checks the real concurrency
// of meshquery's own parallel code, with no suppressions.
//
// Design (simple over fast; only sanitizer builds use it):
// - with_threads(n, fn) opens a scope on the calling thread: a budget of n - 1 extra threads that the parallel_*
//   calls inside fn (on any thread of the scope) may borrow. Budget is taken without waiting and given back at
//   each join, so at most n threads of the scope run at once and nothing can deadlock.
// - parallel_for splits [0, n) into ceil(n / grain) chunks of nearly equal size (between grain / 2 and grain
//   items, as tbb::blocked_range splits with a simple_partitioner); the caller and the borrowed threads take chunks from an atomic counter.
// - parallel_invoke runs b on a borrowed thread (or inline when none is free) and a on the caller.
// - The first exception thrown by a body stops handing out chunks, is kept, and is rethrown by the caller after
//   every thread joined (TBB's behaviour too). A thread that cannot be started just means less parallelism.
// Results never depend on the chunking: the callers write only to their own items (executor.hpp's contract).
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

namespace mq::detail::thread_executor {

/// The thread budget of one with_threads scope, shared by every thread working for it.
struct Scope {
  int threads = 1;                 // the scope's limit, including the thread that opened it
  std::atomic<int> spare{0};       // extra threads that may still be started
};

/// The scope the calling thread works for (nullptr outside with_threads: then everything runs inline).
inline Scope*& current_scope() {
  thread_local Scope* scope = nullptr;
  return scope;
}

/// Sets the calling thread's scope for the lifetime of the guard.
class ScopeGuard {
 public:
  explicit ScopeGuard(Scope* scope) : saved_(current_scope()) { current_scope() = scope; }
  ~ScopeGuard() { current_scope() = saved_; }
  ScopeGuard(const ScopeGuard&) = delete;
  ScopeGuard& operator=(const ScopeGuard&) = delete;

 private:
  Scope* saved_;
};

/// Takes up to `wanted` threads from the current scope's budget without waiting; returns how many it got.
inline int borrow(int wanted) {
  Scope* scope = current_scope();
  if (!scope || wanted <= 0) return 0;
  int spare = scope->spare.load(std::memory_order_relaxed);
  while (spare > 0) {
    const int take = std::min(spare, wanted);
    if (scope->spare.compare_exchange_weak(spare, spare - take, std::memory_order_acq_rel)) return take;
  }
  return 0;
}

inline void give_back(int count) {
  if (count > 0) current_scope()->spare.fetch_add(count, std::memory_order_acq_rel);
}

/// Keeps the first exception thrown by any thread of one parallel call.
class FirstError {
 public:
  void capture() {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (!error_) error_ = std::current_exception();
    failed_.store(true, std::memory_order_release);
  }
  bool failed() const { return failed_.load(std::memory_order_acquire); }
  void rethrow() const {
    if (error_) std::rethrow_exception(error_);
  }

 private:
  std::mutex mutex_;
  std::exception_ptr error_;
  std::atomic<bool> failed_{false};
};

/// Starts work() on up to `count` new threads working for `scope`; returns them (fewer if a start failed).
template <class Work>
std::vector<std::thread> start_threads(int count, Scope* scope, Work& work) {
  std::vector<std::thread> started;
  try {
    started.reserve(static_cast<std::size_t>(count));
    for (int i = 0; i < count; ++i)
      started.emplace_back([scope, &work] {
        const ScopeGuard guard(scope);
        work();
      });
  } catch (...) {
    // std::system_error or bad_alloc: run with the threads that did start (the caller works too).
  }
  return started;
}

/// Number of workers for a user setting: 0 means the enclosing scope's limit (all hardware threads outside one).
inline int resolve_threads(int threads) {
  if (threads > 0) return threads;
  if (const Scope* scope = current_scope()) return scope->threads;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

/// Runs fn() in a scope of `threads` workers (0 = all): nested parallel_* calls use at most that many at once.
template <class Fn>
decltype(auto) with_threads(int threads, Fn&& fn) {
  Scope scope;
  scope.threads = resolve_threads(threads);
  scope.spare.store(scope.threads - 1, std::memory_order_relaxed);
  const ScopeGuard guard(&scope);
  return std::forward<Fn>(fn)();
}

/// Calls body(begin, end) over ceil(n / grain) disjoint chunks covering [0, n), in parallel.
template <class Body>
void parallel_for(std::size_t n, std::size_t grain, Body&& body) {
  if (n == 0) return;
  grain = std::max<std::size_t>(1, grain);
  const std::size_t chunks = (n + grain - 1) / grain;
  if (chunks == 1) {
    body(std::size_t{0}, n);
    return;
  }
  std::atomic<std::size_t> next{0};
  FirstError error;
  auto work = [&] {
    while (!error.failed()) {
      const std::size_t c = next.fetch_add(1, std::memory_order_relaxed);
      if (c >= chunks) return;
      try {
        // Chunk c covers [c n / chunks, (c + 1) n / chunks): sizes differ by at most one.
        body(c * n / chunks, (c + 1) * n / chunks);
      } catch (...) {
        error.capture();
      }
    }
  };
  const int borrowed = borrow(static_cast<int>(std::min<std::size_t>(chunks - 1, 1 << 16)));
  std::vector<std::thread> started = start_threads(borrowed, current_scope(), work);
  work();
  for (std::thread& t : started) t.join();
  give_back(borrowed);
  error.rethrow();
}

/// Runs a() and b() possibly in parallel; rethrows the first exception after both finished.
template <class A, class B>
void parallel_invoke(A&& a, B&& b) {
  FirstError error;
  auto run_b = [&] {
    try {
      b();
    } catch (...) {
      error.capture();
    }
  };
  const int borrowed = borrow(1);
  std::vector<std::thread> started = start_threads(borrowed, current_scope(), run_b);
  try {
    a();
  } catch (...) {
    error.capture();
  }
  if (started.empty()) {
    if (!error.failed()) run_b();
  } else {
    started.front().join();
  }
  give_back(borrowed);
  error.rethrow();
}

}  // namespace mq::detail::thread_executor
