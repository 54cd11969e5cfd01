#pragma once
// The bench's bookkeeping: configuration (quick or full), case registration with the right timing settings,
// the meshquery/reference ratio pairs, validation records, and the reporter that prints the summary at the end.
#include <cstddef>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

namespace mqb {

struct BenchConfig {
  bool quick = false;  ///< small scenes, few iterations: the CI smoke test
  int max_threads = 1;  ///< "all threads" (hardware concurrency)
  double min_time = 0.5;  ///< full mode: seconds per case
};

BenchConfig& config();

/// Registers a case timed in wall-clock time (all cases may be multi-threaded). Quick mode: 2 iterations.
/// `repetitions` > 1 (full mode only) runs the case that many times and reports the fastest run (see RatioReporter):
/// for cases whose single run is short or whose time drifts with the host (builds), on both sides of a ratio.
void add_case(const std::string& name, std::function<void(benchmark::State&)> fn, int repetitions = 1);

/// Declares a ratio to print: speedup = time(reference) / time(meshquery) for the same work (> 1: meshquery is
/// faster). `target` is the goal (0: none). Both names are add_case names; pairs where either side did
/// not run (skipped, filtered out) are listed as missing.
void add_ratio(const std::string& label, const std::string& mq_case, const std::string& ref_case, double target);

/// Records the result of a validation: `mismatches` of `checked` items disagree (`detail` explains the kinds).
/// Printed immediately and in the summary.
void record_check(const std::string& what, std::size_t checked, std::size_t mismatches, const std::string& detail);

/// Fraction of mismatches in the worst check (0 when none ran).
double worst_mismatch_fraction();

/// Console output as usual, plus the per-case times the summary needs.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  using ConsoleReporter::ConsoleReporter;
  void ReportRuns(const std::vector<Run>& reports) override;
  /// The ratio table, the validation table, every case's time and counters, and the skipped cases, as Markdown.
  void write_summary(std::ostream& out) const;
  /// Tab-separated label, speedup, target, met (1/0) rows for the plot.
  void write_tsv(std::ostream& out) const;

 private:
  struct Result {
    std::string name;
    double seconds = 0;  // wall time per iteration (with --benchmark_repetitions: the fastest repetition's)
    int runs = 0;        // repetitions seen
    bool ok = false;
    std::string error;
    std::string counters;  // "Mrays/s 9.3, ..." as reported
  };
  const Result* find(const std::string& name) const;
  std::vector<Result> results_;
};

}  // namespace mqb
