// The executor's contract (build/executor.hpp), for the active backend (TBB, or std::thread under TSan) and for
// the std::thread backend directly (thread_executor.hpp, which TSan builds use): chunks cover [0, n) exactly once,
// at most `grain` items each; the thread limit holds; nesting works; exceptions reach the caller.
#include <doctest/doctest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "build/executor.hpp"
#include "build/thread_executor.hpp"

namespace {

namespace te = mq::detail::thread_executor;

// Each index of [0, n) is visited exactly once; no chunk is split below grain / 2 items (TBB's auto_partitioner may
// leave larger chunks), and none holds more than `max_chunk` items.
template <class ParallelFor>
void check_cover(ParallelFor&& pfor, std::size_t n, std::size_t grain, std::size_t max_chunk) {
  std::vector<std::atomic<int>> visits(n);
  std::atomic<std::size_t> largest{0}, smallest{n};
  std::atomic<int> bad_ranges{0};
  pfor(n, grain, [&](std::size_t begin, std::size_t end) {
    if (begin >= end || end > n) {
      ++bad_ranges;  // no doctest assertion off the test's own thread
      return;
    }
    std::size_t seen = largest.load();
    while (end - begin > seen && !largest.compare_exchange_weak(seen, end - begin)) {
    }
    seen = smallest.load();
    while (end - begin < seen && !smallest.compare_exchange_weak(seen, end - begin)) {
    }
    for (std::size_t i = begin; i < end; ++i) visits[i].fetch_add(1);
  });
  CHECK(bad_ranges.load() == 0);
  int wrong = 0;
  for (std::size_t i = 0; i < n; ++i) wrong += visits[i].load() != 1;
  CHECK(wrong == 0);
  CHECK(largest.load() <= max_chunk);
  CHECK(smallest.load() >= (n <= grain ? n : grain / 2));
}

// Blocks until `count` threads arrived (or a generous timeout passed, so a sequential backend fails, not hangs).
class Rendezvous {
 public:
  explicit Rendezvous(int count) : count_(count) {}
  bool arrive_and_wait() {
    std::unique_lock<std::mutex> lock(mutex_);
    if (++arrived_ >= count_) cv_.notify_all();
    return cv_.wait_for(lock, std::chrono::seconds(30), [&] { return arrived_ >= count_; });
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  int count_;
  int arrived_ = 0;
};

// Recursive parallel sum over [begin, end), as the builders recurse with parallel_invoke.
template <class Invoke>
long long tree_sum(Invoke& invoke, int begin, int end) {
  if (end - begin <= 4) {
    long long s = 0;
    for (int i = begin; i < end; ++i) s += i;
    return s;
  }
  const int mid = begin + (end - begin) / 2;
  long long left = 0, right = 0;
  invoke([&] { left = tree_sum(invoke, begin, mid); }, [&] { right = tree_sum(invoke, mid, end); });
  return left + right;
}

int& nesting() {
  thread_local int depth = 0;
  return depth;
}

}  // namespace

TEST_CASE("executor: chunks cover every index once, not split below grain, on any thread count") {
  auto active = [](std::size_t n, std::size_t g, auto&& body) { mq::detail::parallel_for(n, g, body); };
  auto threads = [](std::size_t n, std::size_t g, auto&& body) { te::parallel_for(n, g, body); };
  for (int t : {1, 2, 3, 8}) {
    CAPTURE(t);
    for (std::size_t n : {0, 1, 7, 256, 257, 1000, 4099}) {
      for (std::size_t grain : {1, 3, 64, 256, 5000}) {
        CAPTURE(n);
        CAPTURE(grain);
        mq::detail::with_threads(t, [&] { check_cover(active, n, grain, n); });
        te::with_threads(t, [&] { check_cover(threads, n, grain, grain); });  // and at most grain items
      }
    }
  }
  // Outside any scope the std::thread backend runs inline and still covers everything.
  check_cover(threads, 1000, 10, 10);
}

TEST_CASE("executor: std::thread backend really runs chunks and invokes in parallel, within the limit") {
  SUBCASE("two chunks meet, so they ran at once") {
    Rendezvous meet(2);
    std::atomic<int> met{0};
    te::with_threads(2, [&] { te::parallel_for(2, 1, [&](std::size_t, std::size_t) { met += meet.arrive_and_wait(); }); });
    CHECK(met.load() == 2);
  }
  SUBCASE("both sides of an invoke meet") {
    Rendezvous meet(2);
    std::atomic<int> met{0};
    te::with_threads(2, [&] { te::parallel_invoke([&] { met += meet.arrive_and_wait(); }, [&] { met += meet.arrive_and_wait(); }); });
    CHECK(met.load() == 2);
  }
  SUBCASE("never more threads at once than the scope allows, nested calls included") {
    for (int limit : {1, 2, 3}) {
      std::atomic<int> running{0}, peak{0};
      // Counts threads, not chunks: a thread inside a nested chunk is still one thread.
      auto enter = [&] {
        if (nesting()++ > 0) return;
        const int now = ++running;
        int p = peak.load();
        while (now > p && !peak.compare_exchange_weak(p, now)) {
        }
      };
      auto leave = [&] {
        if (--nesting() == 0) --running;
      };
      te::with_threads(limit, [&] {
        te::parallel_for(64, 1, [&](std::size_t, std::size_t) {
          enter();
          te::parallel_for(8, 1, [&](std::size_t, std::size_t) {
            enter();
            std::this_thread::yield();
            leave();
          });
          leave();
        });
      });
      CHECK(peak.load() <= limit);
      CHECK(peak.load() >= 1);
      CHECK(running.load() == 0);
    }
  }
  CHECK(te::with_threads(3, [] { return te::resolve_threads(0); }) == 3);
  CHECK(te::with_threads(3, [] { return te::resolve_threads(5); }) == 5);
}

TEST_CASE("executor: nested parallel_invoke recursion gives the sequential result") {
  auto active = [](auto&& a, auto&& b) { mq::detail::parallel_invoke(a, b); };
  auto threads = [](auto&& a, auto&& b) { te::parallel_invoke(a, b); };
  const long long want = 5000LL * 4999 / 2;
  for (int t : {1, 2, 4}) {
    CHECK(mq::detail::with_threads(t, [&] { return tree_sum(active, 0, 5000); }) == want);
    CHECK(te::with_threads(t, [&] { return tree_sum(threads, 0, 5000); }) == want);
  }
}

TEST_CASE("executor: an exception in a body reaches the caller after all work stopped") {
  for (int t : {1, 2, 4}) {
    std::atomic<int> calls{0};
    CHECK_THROWS_AS(te::with_threads(t, [&] {
                      te::parallel_for(100, 1, [&](std::size_t b, std::size_t) {
                        ++calls;
                        if (b == 10) throw std::runtime_error("chunk 10");
                      });
                    }),
                    std::runtime_error);
    CHECK(calls.load() >= 1);
    CHECK_THROWS_AS(mq::detail::with_threads(t, [&] {
                      mq::detail::parallel_for(100, 1, [&](std::size_t b, std::size_t) {
                        if (b == 10) throw std::runtime_error("chunk 10");
                      });
                    }),
                    std::runtime_error);
    CHECK_THROWS_AS(te::with_threads(t, [&] { te::parallel_invoke([] {}, [] { throw std::logic_error("b"); }); }),
                    std::logic_error);
    CHECK_THROWS_AS(te::with_threads(t, [&] { te::parallel_invoke([] { throw std::logic_error("a"); }, [] {}); }),
                    std::logic_error);
    // The scope's budget came back after the failed call: a following call in the same scope still runs in parallel.
    Rendezvous meet(2);
    std::atomic<int> met{0};
    te::with_threads(2, [&] {
      try {
        te::parallel_for(8, 1, [](std::size_t, std::size_t) { throw std::runtime_error("all"); });
      } catch (const std::runtime_error&) {
      }
      te::parallel_for(2, 1, [&](std::size_t, std::size_t) { met += meet.arrive_and_wait(); });
    });
    CHECK(met.load() == 2);
  }
}
