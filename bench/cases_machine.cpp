// The machine's own "2 threads vs 1" ceiling, for reading the rows that compare meshquery on all threads with one
// thread (issue 4's target 1.9): three loops whose work splits perfectly into independent pieces, run the same way
// the bench runs a reference on N threads (run_chunks: a kept TBB arena, a plain loop on one thread), each the
// limit of one kind of work:
// - compute: independent multiply-add chains in registers (no memory traffic) — what a compute-bound kernel can gain;
// - l2_chase: a dependent pointer chase through a 256 KiB cycle (fits each core's L2) — a latency-bound kernel;
// - dram_read: summing 256 MiB (far beyond the caches) — a bandwidth-bound one.
// On dedicated hardware the first two reach 2.0; a VM whose two vCPUs are SMT siblings of one physical core, or
// whose host runs other guests, shows less. These rows carry no target: they say what the machine allows, measured
// in the same run as the rows they qualify. With --mq_rounds they run again in every round (run_rounds), like the
// target rows' cases.
#include <cstddef>
#include <cstdint>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "bench_cases.hpp"
#include "bench_parallel.hpp"
#include "bench_registry.hpp"

namespace mqb {
namespace {

/// Pieces of every loop: enough for an even split over 2 threads whatever TBB's chunking.
constexpr std::size_t kPieces = 64;

/// GCC/Clang vector of 16 floats: one AVX-512 register, two AVX2 ones.
typedef float Float16 __attribute__((vector_size(64)));

/// One piece of the compute loop: 8 independent multiply-add chains of 16 lanes (as many registers as the target
/// needs: at least 8 chains in flight keep the vector pipes busy over their latency), `steps` rounds. Returns a
/// value that depends on every step.
float fma_piece(std::size_t piece, int steps) {
  Float16 acc[8];
  for (int k = 0; k < 8; ++k)
    for (int i = 0; i < 16; ++i) acc[k][i] = 1.0f + 1e-3f * static_cast<float>(piece + k + i);
  const Float16 mul = acc[0] * 0.0f + 0.999999f, add = acc[0] * 0.0f + 1e-6f;
  for (int s = 0; s < steps; ++s) {
    for (int k = 0; k < 8; ++k) acc[k] = acc[k] * mul + add;  // float: never folded into a closed form
  }
  float sum = 0.0f;
  for (int k = 0; k < 8; ++k)
    for (int i = 0; i < 16; ++i) sum += acc[k][i];
  return sum;
}

/// A single cycle through `n` slots in random order (slot i holds the next slot's index).
std::vector<std::uint32_t> chase_cycle(std::size_t n) {
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::shuffle(order.begin() + 1, order.end(), std::mt19937(7));
  std::vector<std::uint32_t> next(n);
  for (std::size_t i = 0; i < n; ++i) next[order[i]] = order[(i + 1) % n];
  return next;
}

void register_compute(int threads) {
  const int steps = config().quick ? 2000 : 100000;
  add_case(case_name("machine", "ceiling", "compute", threads), [=](benchmark::State& st) {
    for (auto _ : st) {
      std::vector<float> out(kPieces);
      run_chunks(kPieces, threads, 1, [&](std::size_t b, std::size_t e) {
        for (std::size_t p = b; p < e; ++p) out[p] = fma_piece(p, steps);
      });
      benchmark::DoNotOptimize(out.data());
    }
  });
}

void register_l2_chase(int threads) {
  const std::size_t hops = config().quick ? 2000 : 100000;
  add_case(case_name("machine", "ceiling", "l2_chase", threads), [=](benchmark::State& st) {
    static const std::vector<std::uint32_t> next = chase_cycle((256u << 10) / sizeof(std::uint32_t));
    for (auto _ : st) {
      std::vector<std::uint32_t> out(kPieces);
      run_chunks(kPieces, threads, 1, [&](std::size_t b, std::size_t e) {
        for (std::size_t p = b; p < e; ++p) {
          std::uint32_t at = static_cast<std::uint32_t>(p * 4099 % next.size());
          for (std::size_t h = 0; h < hops; ++h) at = next[at];
          out[p] = at;
        }
      });
      benchmark::DoNotOptimize(out.data());
    }
  });
}

void register_dram_read(int threads) {
  const std::size_t floats = (config().quick ? std::size_t{16} << 20 : std::size_t{256} << 20) / sizeof(float);
  add_case(case_name("machine", "ceiling", "dram_read", threads), [=](benchmark::State& st) {
    static std::vector<float> data;
    if (data.size() != floats) data.assign(floats, 1.0f);  // touched once, outside the timing
    const std::size_t per_piece = floats / kPieces;
    for (auto _ : st) {
      std::vector<float> out(kPieces);
      run_chunks(kPieces, threads, 1, [&](std::size_t b, std::size_t e) {
        for (std::size_t p = b; p < e; ++p) {
          Float16 acc[4] = {};
          const float* at = data.data() + p * per_piece;
          for (std::size_t i = 0; i + 64 <= per_piece; i += 64)
            for (int k = 0; k < 4; ++k) {
              Float16 v;
              __builtin_memcpy(&v, at + i + 16 * k, sizeof v);
              acc[k] += v;
            }
          const Float16 s = acc[0] + acc[1] + acc[2] + acc[3];
          out[p] = s[0] + s[15];
        }
      });
      benchmark::DoNotOptimize(out.data());
    }
  });
}

}  // namespace

void register_machine_cases() {
  const std::vector<int> ts = thread_counts();
  if (ts.size() < 2) return;  // one core: no ceiling to measure
  for (int t : ts) {
    register_compute(t);
    register_l2_chase(t);
    register_dram_read(t);
  }
  const int n = ts.back();
  const std::string N = std::to_string(n);
  add_ratio("machine ceiling: independent multiply-add chains, " + N + " threads vs 1",
            case_name("machine", "ceiling", "compute", n), case_name("machine", "ceiling", "compute", 1), 0);
  add_ratio("machine ceiling: L2-resident pointer chase, " + N + " threads vs 1",
            case_name("machine", "ceiling", "l2_chase", n), case_name("machine", "ceiling", "l2_chase", 1), 0);
  add_ratio("machine ceiling: 256 MiB streaming read, " + N + " threads vs 1",
            case_name("machine", "ceiling", "dram_read", n), case_name("machine", "ceiling", "dram_read", 1), 0);
}

std::vector<std::string> machine_case_names() {
  std::vector<std::string> names;
  const std::vector<int> ts = thread_counts();
  if (ts.size() < 2) return names;
  for (int t : ts)
    for (const char* kind : {"compute", "l2_chase", "dram_read"})
      names.push_back(case_name("machine", "ceiling", kind, t));
  return names;
}

}  // namespace mqb
