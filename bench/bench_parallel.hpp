#pragma once
// How the bench runs the reference libraries on N threads: the same way meshquery does, a TBB arena of N threads
// (one per thread count, made once and kept, as meshquery keeps its own) over chunks of the query span, and a
// plain loop for one thread, the references' best case.
#include <cstddef>
#include <map>
#include <memory>
#include <mutex>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

namespace mqb {

/// The bench's arena of `threads` threads, created on first use and kept for the run: a fresh arena per call
/// would charge every reference call the arena's set-up and the workers' wake-up, which meshquery's timed calls
/// (its arenas are kept per process) do not pay.
inline tbb::task_arena& reference_arena(int threads) {
  static std::mutex mutex;
  static std::map<int, std::unique_ptr<tbb::task_arena>> arenas;
  const std::lock_guard<std::mutex> lock(mutex);
  std::unique_ptr<tbb::task_arena>& a = arenas[threads];
  if (!a) {
    a = std::make_unique<tbb::task_arena>(threads);
    a->initialize();
  }
  return *a;
}

/// Calls body(begin, end) over chunks of [0, n) on `threads` threads (1: one call on the calling thread).
template <class Body>
void run_chunks(std::size_t n, int threads, std::size_t grain, const Body& body) {
  if (threads <= 1 || n <= grain) {
    body(std::size_t{0}, n);
    return;
  }
  reference_arena(threads).execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain),
                      [&](const tbb::blocked_range<std::size_t>& r) { body(r.begin(), r.end()); });
  });
}

/// Runs fn() inside an arena of `threads` threads, so a library's own TBB parallelism uses at most that many.
template <class Fn>
void in_arena(int threads, const Fn& fn) {
  reference_arena(threads).execute(fn);
}

}  // namespace mqb
