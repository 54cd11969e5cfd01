#!/usr/bin/env bash
# meshquery's one entry point for newcomers and CI.
#   tools/run.sh deps      install missing Debian packages (quiet and fast when all are present)
#   tools/run.sh build     deps + Release build in build/
#   tools/run.sh demo      build + render the embedded default scene to out/demo.png, print throughput
#   tools/run.sh test      build + the whole test suite (ctest)
#   tools/run.sh bench     build + the benchmark suite (quick mode: MQ_BENCH_QUICK=1 or --quick)
#   tools/run.sh bench-report  build + full bench run, regenerating bench/RESULTS.md and bench/ratios.png
#   tools/run.sh sanitize  the test suite under AddressSanitizer + UBSan (build-asan/), and the concurrency
#                          tests under ThreadSanitizer (build-tsan/)
#   tools/run.sh portable  the test suite on the portable build (MQ_PORTABLE=ON, AVX2 baseline) in build-portable/
#   tools/run.sh fuzz      clang libFuzzer targets (tree-file loader, queries on a fuzzed tree against the naive
#                          baseline, OFF and PLY readers, mesh import along the CLI's path) built with ASan + UBSan in
#                          build-fuzz/, each run for MQ_FUZZ_SECONDS (default 20) over its checked-in seed corpus
# Environment: MQ_BUILD_DIR (default build), MQ_JOBS (default: all cores), MQ_CMAKE_ARGS (extra cmake flags).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${MQ_BUILD_DIR:-$root/build}"
jobs="${MQ_JOBS:-$(nproc)}"

# Everything the project builds, tests and benchmarks against: Debian 12 packages.
packages=(
  cmake g++ make pkg-config ca-certificates
  libtbb-dev libxsimd-dev doctest-dev libbenchmark-dev       # engine and tests
  libassimp-dev libcli11-dev libstb-dev libxxhash-dev        # CLI: import, arguments, PNG, checksums
  libembree-dev libcgal-dev libfcl-dev libcgal-demo          # reference libraries and real meshes
  gnuplot-nox                                                # bench/report.sh plot
  clang libclang-rt-14-dev                                   # fuzzers and sanitizer runtimes
)

log() { printf 'run.sh: %s\n' "$*" >&2; }

cmd_deps() {
  local missing=()
  for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  log "installing missing packages: ${missing[*]}"
  local sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
}

cmd_build() {
  cmd_deps
  # shellcheck disable=SC2086
  cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release ${MQ_CMAKE_ARGS:-} >/dev/null
  cmake --build "$build_dir" -j "$jobs"
}

cmd_test() {
  cmd_build
  ctest --test-dir "$build_dir" --output-on-failure -j "$jobs"
}

# A Debug-ish (-O1 -g) instrumented build of engine + tests only, in its own directory.
sanitizer_build() {
  local dir="$1" sanitizers="$2"
  cmd_deps
  cmake -S "$root" -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
    -DMQ_SANITIZE="$sanitizers" -DMQ_BUILD_BENCH=OFF -DMQ_BUILD_TOOLS=OFF >/dev/null
  cmake --build "$dir" -j "$jobs" --target meshquery_tests
}

# The tests run under TSan (the full suite would take too long there): the executor's, and the concurrency tests
# (threads sharing one scene, single and batch queries; parallel builds, several at once, of BVH4/8 and KD-tree
# sized to reach every parallel path). MQ_TSAN_TESTS overrides the filter, e.g. to add the bigger determinism
# tests: MQ_TSAN_TESTS='*concurren*,executor*,*determinis*,*identical for 1 and 2 threads*' (about 3 more minutes).
tsan_tests="${MQ_TSAN_TESTS:-*concurren*,executor*}"

cmd_sanitize() {
  local asan_dir="${MQ_ASAN_DIR:-$root/build-asan}" tsan_dir="${MQ_TSAN_DIR:-$root/build-tsan}"
  sanitizer_build "$asan_dir" "address;undefined"
  log "running the test suite under ASan + UBSan"
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    LSAN_OPTIONS="suppressions=$root/tools/lsan.supp" "$asan_dir/tests/meshquery_tests" --no-intro --minimal
  # Under TSan the engine's executor runs on plain std::thread instead of (uninstrumented) TBB, so TSan sees every
  # hand-over and needs no suppressions (engine/src/build/executor.hpp).
  sanitizer_build "$tsan_dir" "thread"
  log "running the concurrency and executor tests under TSan"
  TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1" "$tsan_dir/tests/meshquery_tests" --no-intro --minimal \
    --test-case="$tsan_tests"
}

cmd_fuzz() {
  local dir="${MQ_FUZZ_DIR:-$root/build-fuzz}"
  cmd_deps
  cmake -S "$root" -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ -DMQ_BUILD_FUZZ=ON \
    -DMQ_SANITIZE="address;undefined" -DMQ_BUILD_TESTS=OFF -DMQ_BUILD_TOOLS=OFF -DMQ_BUILD_BENCH=OFF \
    -DMQ_FUZZ_SECONDS="${MQ_FUZZ_SECONDS:-20}" >/dev/null
  cmake --build "$dir" -j "$jobs" --target tree_loader_fuzzer tree_query_fuzzer off_reader_fuzzer ply_reader_fuzzer \
    mesh_import_fuzzer
  log "running the fuzzers over their seed corpora"
  ctest --test-dir "$dir" --output-on-failure -R '^fuzz_'
}

# The portable build (MQ_PORTABLE=ON: an AVX2+FMA baseline instead of -march=native), as a distribution would ship
# it: engine + tests only, in its own directory, then the whole test suite.
cmd_portable() {
  local dir="${MQ_PORTABLE_DIR:-$root/build-portable}"
  cmd_deps
  cmake -S "$root" -B "$dir" -DCMAKE_BUILD_TYPE=Release -DMQ_PORTABLE=ON -DMQ_BUILD_BENCH=OFF -DMQ_BUILD_TOOLS=OFF \
    >/dev/null
  cmake --build "$dir" -j "$jobs" --target meshquery_tests
  log "running the test suite on the portable (AVX2 baseline) build"
  "$dir/tests/meshquery_tests" --no-intro --minimal
}

cmd_demo() {
  cmd_build
  mkdir -p "$root/out"
  "$build_dir/tools/meshquery" render -o "$root/out/demo.png"
  log "wrote $root/out/demo.png"
}

cmd_bench() {
  cmd_build
  "$build_dir/bench/meshquery_bench" "$@"
}

cmd_bench_report() {
  cmd_build
  MQ_BUILD_DIR="$build_dir" "$root/bench/report.sh" "$@"
}

case "${1:-}" in
  deps) cmd_deps ;;
  build) cmd_build ;;
  test) cmd_test ;;
  demo) cmd_demo ;;
  bench) shift; cmd_bench "$@" ;;
  bench-report) shift; cmd_bench_report "$@" ;;
  sanitize) cmd_sanitize ;;
  fuzz) cmd_fuzz ;;
  portable) cmd_portable ;;
  *) echo "usage: tools/run.sh deps|build|demo|test|bench|bench-report|sanitize|fuzz|portable" >&2; exit 2 ;;
esac
