#!/usr/bin/env bash
# Regenerates bench/RESULTS.md and bench/ratios.png from one bench run.
#   bench/report.sh [--quick] [extra meshquery_bench flags]      (tools/run.sh bench-report builds first)
# Environment: MQ_BUILD_DIR (default build). Raw outputs (console, JSON, summary, TSV) go to $MQ_BUILD_DIR/bench/report.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${MQ_BUILD_DIR:-$root/build}"
bench="$build_dir/bench/meshquery_bench"
out="$build_dir/bench/report"
[ -x "$bench" ] || { echo "report.sh: $bench not built (tools/run.sh build)" >&2; exit 1; }
mkdir -p "$out"

commit="$(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)"
git -C "$root" diff --quiet HEAD 2>/dev/null || commit="$commit (with uncommitted changes)"
load_before="$(cut -d' ' -f1-3 /proc/loadavg)"
started="$(date -u '+%Y-%m-%d %H:%M UTC')"
cmd="tools/run.sh bench-report$(printf ' %q' "$@")"
[ $# -eq 0 ] && cmd="tools/run.sh bench-report"
mode=full
reps=""
rounds=""
interleaved=""
for a in "$@"; do
  [ "$a" = --quick ] && mode="quick (CI-sized: small scenes, 2 iterations per case)"
  case "$a" in
    --benchmark_repetitions=*) reps="${a#--benchmark_repetitions=}" ;;
    --mq_rounds=*) rounds="${a#--mq_rounds=}" ;;
    --benchmark_enable_random_interleaving=true) interleaved="; repetitions of all cases run in random order, so slow drift of the machine's load spreads over every case" ;;
  esac
done

# Sample the 1-minute load average while the bench runs (2 cores: above ~2 means other work competed with it).
( while :; do cut -d' ' -f1 /proc/loadavg >> "$out/load.txt"; sleep 15; done ) &
sampler=$!
: > "$out/load.txt"
set +e
"$bench" "$@" --mq_summary="$out/summary.md" --mq_tsv="$out/ratios.tsv" \
  --benchmark_out="$out/bench.json" --benchmark_out_format=json 2>&1 | tee "$out/console.txt"
status=${PIPESTATUS[0]}
set -e
kill "$sampler" 2>/dev/null || true
load_during="$(sort -n "$out/load.txt" | awk '{a[NR]=$1} END {if (NR) printf "min %s, median %s, max %s over %d samples", a[1], a[int((NR+1)/2)], a[NR], NR}')"
load_after="$(cut -d' ' -f1-3 /proc/loadavg)"
[ -s "$out/summary.md" ] || { echo "report.sh: the bench wrote no summary (exit $status)" >&2; exit 1; }

plot_line="(no plot: gnuplot not installed — apt-get install gnuplot-nox)"
# The plot shows the ratios that have a target (the table has them all).
awk -F'\t' 'NR == 1 || $3 > 0' "$out/ratios.tsv" > "$out/plot.tsv"
if [ "$(wc -l < "$out/plot.tsv")" -le 1 ]; then
  plot_line="(no plot: no ratio could be computed in this run)"
elif command -v gnuplot >/dev/null; then
  gnuplot -e "in='$out/plot.tsv'; out='$root/bench/ratios.png'; title='meshquery speedup over Embree 3 / CGAL / FCL (cases with a target), commit $commit'" \
    "$root/bench/plot.gp"
  plot_line="![speedups](ratios.png)"
fi

cpu="$(lscpu | sed -n 's/^Model name: *//p' | head -1)"
isa="$(grep -o -w -E 'avx512f|avx2' /proc/cpuinfo | sort -u | tr '\n' ' ')"
{
  echo "# Benchmark results"
  echo
  echo "Regenerate with \`$cmd\` (mode: $mode). Raw console output, JSON and the tables of the last"
  echo "run are written to \`build/bench/report/\`."
  echo
  echo "- Run: $started, commit $commit, bench exit status $status"
  echo "- Machine: $cpu, $(nproc) cores, $(free -g | awk '/^Mem:/{print $2}') GiB, ISA: $isa; Debian $(cat /etc/debian_version)"
  echo "- Load average (1/5/15 min) before: $load_before, after: $load_after; 1-min load sampled every 15 s during"
  echo "  the run: $load_during (2 cores: a load above 2 means other processes competed with the bench)"
  echo "- Speedup = reference wall time / meshquery wall time for the same queries on the same thread count in"
  echo "  the same process (> 1: meshquery faster). Targets are the issues' goals."
  if [ "$mode" = full ]; then
    echo "- Build and tree-file load times (both sides) are the fastest of 3 repetitions (bench/NOTES.md)."
  fi
  if [ -n "$rounds" ] && [ "$mode" = full ]; then
    echo "- After the main pass, every case that a ratio row with a target compares (under 2 s per iteration) ran"
    echo "  $rounds more time(s), one case at a time, the order reversed each round; each case's time is its fastest run"
    echo "  over all passes, for meshquery and the references alike (run_rounds in bench/bench_registry.hpp)."
  fi
  if [ -n "$reps" ]; then
    echo "- Each time is the fastest of $reps repetitions (per repetition: the mean over its iterations), for meshquery"
    echo "  and the references alike$interleaved."
  fi
  echo
  echo "$plot_line"
  echo
  cat "$out/summary.md"
  if [ -f "$root/bench/NOTES.md" ]; then echo; cat "$root/bench/NOTES.md"; fi
} > "$root/bench/RESULTS.md"
echo "report.sh: wrote bench/RESULTS.md and bench/ratios.png" >&2
exit "$status"
