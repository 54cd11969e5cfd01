#include "bench_registry.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <ostream>

namespace mqb {
namespace {

struct Ratio {
  std::string label, mq, ref;
  double target;
};
struct Check {
  std::string what, detail;
  std::size_t checked, mismatches;
};

std::vector<Ratio>& ratios() {
  static std::vector<Ratio> r;
  return r;
}
std::vector<Check>& checks() {
  static std::vector<Check> c;
  return c;
}

}  // namespace

BenchConfig& config() {
  static BenchConfig c;
  return c;
}

void add_case(const std::string& name, std::function<void(benchmark::State&)> fn, int repetitions) {
  auto* b = benchmark::RegisterBenchmark(name.c_str(), [fn](benchmark::State& s) { fn(s); });
  b->UseRealTime()->Unit(benchmark::kMillisecond);
  if (config().quick) {
    b->Iterations(2);
  } else {
    b->MinTime(config().min_time);
    if (repetitions > 1) b->Repetitions(repetitions);
  }
}

void add_ratio(const std::string& label, const std::string& mq_case, const std::string& ref_case, double target) {
  ratios().push_back({label, mq_case, ref_case, target});
}

void record_check(const std::string& what, std::size_t checked, std::size_t mismatches, const std::string& detail) {
  std::fprintf(stderr, "check %-58s %zu/%zu mismatches%s%s\n", what.c_str(), mismatches, checked,
               detail.empty() ? "" : "  ", detail.c_str());
  checks().push_back({what, detail, checked, mismatches});
}

double worst_mismatch_fraction() {
  double worst = 0;
  for (const Check& c : checks())
    if (c.checked > 0) worst = std::max(worst, static_cast<double>(c.mismatches) / static_cast<double>(c.checked));
  return worst;
}

bool RatioReporter::ReportContext(const Context& context) {
  if (context_shown_) return true;
  context_shown_ = true;
  if (json_) json_->ReportContext(context);
  return ConsoleReporter::ReportContext(context);
}

void RatioReporter::tee_json(std::ostream& out) {
  json_ = std::make_unique<benchmark::JSONReporter>();
  json_->SetOutputStream(&out);
  json_->SetErrorStream(&std::cerr);
}

void RatioReporter::finish_json() {
  if (json_) json_->Finalize();
}

std::vector<std::string> RatioReporter::target_cases(double max_seconds) const {
  std::vector<std::string> names;
  for (const Ratio& q : ratios()) {
    if (q.target <= 0) continue;
    for (const std::string* n : {&q.mq, &q.ref}) {
      const Result* r = find(*n);
      if (r && r->ok && r->seconds <= max_seconds && std::find(names.begin(), names.end(), *n) == names.end())
        names.push_back(*n);
    }
  }
  return names;
}

void run_rounds(RatioReporter& reporter, const std::vector<std::string>& names, int rounds) {
  // A filter that matches exactly this case: its name, then the "/" of the framework's suffix (min_time, ...).
  auto exact = [](const std::string& name) {
    std::string re = "^";
    for (char c : name) {
      if (std::strchr(".[]{}()\\*+?^$|", c)) re += '\\';
      re += c;
    }
    return re + "/";
  };
  for (int round = 0; round < rounds; ++round) {
    std::fprintf(stderr, "round %d of %d: %zu cases again\n", round + 1, rounds, names.size());
    for (std::size_t k = 0; k < names.size(); ++k)
      benchmark::RunSpecifiedBenchmarks(&reporter, exact(names[round % 2 == 0 ? k : names.size() - 1 - k]));
  }
}

void RatioReporter::ReportRuns(const std::vector<Run>& reports) {
  ConsoleReporter::ReportRuns(reports);
  if (json_) json_->ReportRuns(reports);
  for (const Run& r : reports) {
    if (r.run_type != Run::RT_Iteration) continue;
    Result res;
    res.name = r.run_name.function_name;
    res.ok = !r.error_occurred && r.iterations > 0;
    res.error = r.error_message;
    if (res.ok) res.seconds = r.real_accumulated_time / static_cast<double>(r.iterations);
    for (const auto& [key, counter] : r.counters) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "%s%s %.4g", res.counters.empty() ? "" : ", ", key.c_str(), counter.value);
      res.counters += buf;
    }
    // Repetitions (--benchmark_repetitions, ideally with --benchmark_enable_random_interleaving) of a case are
    // folded into one result: the fastest repetition, for meshquery and the references alike.
    res.runs = 1;
    auto same = std::find_if(results_.begin(), results_.end(), [&](const Result& x) { return x.name == res.name; });
    if (same == results_.end()) {
      results_.push_back(std::move(res));
    } else if (res.ok && (!same->ok || res.seconds < same->seconds)) {
      res.runs = same->runs + 1;
      *same = std::move(res);
    } else {
      ++same->runs;
    }
  }
}

const RatioReporter::Result* RatioReporter::find(const std::string& name) const {
  for (const Result& r : results_)
    if (r.name == name) return &r;
  return nullptr;
}

void RatioReporter::write_summary(std::ostream& out) const {
  char line[512];
  out << "| case | meshquery ms | reference ms | speedup | target | |\n|---|---:|---:|---:|---:|---|\n";
  for (const Ratio& q : ratios()) {
    const Result* m = find(q.mq);
    const Result* r = find(q.ref);
    if (!m || !r) continue;  // filtered out of this run
    if (!m->ok || !r->ok) {
      std::snprintf(line, sizeof line, "| %s | %s | %s | - | %s | skipped |\n", q.label.c_str(),
                    m->ok ? "ok" : "skip", r->ok ? "ok" : "skip",
                    q.target > 0 ? (std::to_string(q.target).substr(0, 4) + "x").c_str() : "");
      out << line;
      continue;
    }
    const double speedup = r->seconds / m->seconds;
    const char* verdict = q.target <= 0 ? "" : (speedup >= q.target ? "meets" : "below");
    std::snprintf(line, sizeof line, "| %s | %.3f | %.3f | %.3gx | %s | %s |\n", q.label.c_str(), m->seconds * 1e3,
                  r->seconds * 1e3, speedup, q.target > 0 ? (std::to_string(q.target).substr(0, 4) + "x").c_str() : "",
                  verdict);
    out << line;
  }
  out << "\n| validation (meshquery vs reference, same queries) | checked | mismatches | detail |\n|---|---:|---:|---|\n";
  for (const Check& c : checks()) {
    std::snprintf(line, sizeof line, "| %s | %zu | %zu | %s |\n", c.what.c_str(), c.checked, c.mismatches,
                  c.detail.c_str());
    out << line;
  }
  out << "\n| case (wall time per iteration) | ms | counters |\n|---|---:|---|\n";
  for (const Result& r : results_) {
    if (!r.ok) continue;
    std::snprintf(line, sizeof line, "| %s | %.3f | %s |\n", r.name.c_str(), r.seconds * 1e3, r.counters.c_str());
    out << line;
  }
  bool header = false;
  for (const Result& r : results_) {
    if (r.ok) continue;
    if (!header) out << "\nSkipped cases:\n\n", header = true;
    out << "- " << r.name << ": " << r.error << "\n";
  }
}

void RatioReporter::write_tsv(std::ostream& out) const {
  out << "label\tspeedup\ttarget\tmet\n";
  for (const Ratio& q : ratios()) {
    const Result* m = find(q.mq);
    const Result* r = find(q.ref);
    if (!m || !r || !m->ok || !r->ok) continue;
    const double speedup = r->seconds / m->seconds;
    out << q.label << '\t' << speedup << '\t' << q.target << '\t' << (q.target <= 0 || speedup >= q.target ? 1 : 0)
        << '\n';
  }
}

}  // namespace mqb
