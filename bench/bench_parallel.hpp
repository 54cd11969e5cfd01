#pragma once
// How the bench runs the reference libraries on N threads: the same way meshquery does, a TBB arena of N threads
// over chunks of the query span (and a plain loop for one thread, the references' best case).
#include <cstddef>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

namespace mqb {

/// Calls body(begin, end) over chunks of [0, n) on `threads` threads (1: one call on the calling thread).
template <class Body>
void run_chunks(std::size_t n, int threads, std::size_t grain, const Body& body) {
  if (threads <= 1 || n <= grain) {
    body(std::size_t{0}, n);
    return;
  }
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain),
                      [&](const tbb::blocked_range<std::size_t>& r) { body(r.begin(), r.end()); });
  });
}

/// Runs fn() inside an arena of `threads` threads, so a library's own TBB parallelism uses at most that many.
template <class Fn>
void in_arena(int threads, const Fn& fn) {
  tbb::task_arena arena(threads);
  arena.execute(fn);
}

}  // namespace mqb
