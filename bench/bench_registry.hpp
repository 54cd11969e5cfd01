#pragma once
// The bench's bookkeeping: configuration (quick or full), case registration with the right timing settings,
// the meshquery/reference ratio pairs, validation records, and the reporter that prints the summary at the end.
#include <cstddef>
#include <functional>
#include <iosfwd>
#include <memory>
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
/// Several calls of benchmark::RunSpecifiedBenchmarks may report to one RatioReporter (the main pass, then the
/// rounds of run_rounds): every run of a case counts, and the fastest is the case's time. The console shows the
/// context once; with tee_json, every run also goes to one JSON document (Google Benchmark's own --benchmark_out
/// would be rewritten by each call).
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  using ConsoleReporter::ConsoleReporter;
  bool ReportContext(const Context& context) override;
  void ReportRuns(const std::vector<Run>& reports) override;
  /// Also writes every run to `out` as Google Benchmark's JSON (call before the first pass; finish_json after the
  /// last).
  void tee_json(std::ostream& out);
  void finish_json();
  /// The cases of the ratio rows with a target that ran without error and take at most `max_seconds` per
  /// iteration, each once, in the order of the rows.
  std::vector<std::string> target_cases(double max_seconds) const;
  /// True when case `name` ran without error in an earlier pass.
  bool ran(const std::string& name) const {
    const Result* r = find(name);
    return r != nullptr && r->ok;
  }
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
  bool context_shown_ = false;
  std::unique_ptr<benchmark::JSONReporter> json_;
};

/// The bench's answer to a noisy host: after the main pass, `rounds` more runs of every case in `names` (one
/// RunSpecifiedBenchmarks call per case, forward on even rounds and backward on odd ones, so both sides of a
/// ratio are run again minutes apart and in both orders). Each case's time is then its fastest run over all
/// passes, for meshquery and the references alike.
void run_rounds(RatioReporter& reporter, const std::vector<std::string>& names, int rounds);

}  // namespace mqb
