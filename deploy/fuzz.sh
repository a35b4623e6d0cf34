#!/usr/bin/env bash
# Coverage-guided fuzzing of every reader of outside bytes (tests/fuzz/README.md):
#   bash deploy/fuzz.sh [SECONDS_PER_TARGET]     (default 5: the short run of the test command)
# Builds the libFuzzer targets with clang under ASan + UBSan into ./build-fuzz (or
# $SCANRIG_FUZZ_BUILD_DIR), runs each from its committed seed corpus (tests/fuzz/corpus/<target>,
# never modified: new inputs go to build-fuzz/corpus/<target>) for SECONDS_PER_TARGET, prints
# a table (runs, executions per second, coverage, corpus size) and stops at the first crash,
# leak or timeout with the reproducer saved in build-fuzz/crashes/ (rerun it: the target's binary
# with the file as its argument). SCANRIG_FUZZ_TARGETS="ply bvh" runs only those.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-5}
build=${SCANRIG_FUZZ_BUILD_DIR:-build-fuzz}
targets=${SCANRIG_FUZZ_TARGETS:-"draco ply obj landmarks settings bvh displacement template submit_header"}
export CCACHE_DIR=${CCACHE_DIR:-$HOME/.cache/ccache} CCACHE_BASEDIR=$PWD
if [ ! -f "$build/CMakeCache.txt" ]; then
  mkdir -p "$build"
  # Warnings stay warnings here: clang's set differs from the GCC the main build is held to.
  CC=clang CXX=clang++ cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DSCANRIG_FUZZ=ON -DSCANRIG_SANITIZE=ON -DSCANRIG_WERROR=OFF -DSCANRIG_BUILD_BENCHMARKS=OFF \
    > "$build/configure.log" 2>&1 || { cat "$build/configure.log"; exit 1; }
fi
# shellcheck disable=SC2086  # a list of target names
cmake --build "$build" -j "${SCANRIG_JOBS:-$(nproc)}" --target $(printf 'fuzz_%s ' $targets)
mkdir -p "$build/crashes" "$build/logs"
printf '| target | runs | exec/s | coverage (edges) | features | corpus | result |\n|---|---|---|---|---|---|---|\n'
status=0
for t in $targets; do
  seeds=tests/fuzz/corpus/$t
  if [ ! -d "$seeds" ]; then
    echo "fuzz: no seed corpus $seeds (write it: build/tests/fuzz/fuzz_write_seeds tests/fuzz/corpus)" >&2
    exit 1
  fi
  work=$build/corpus/$t
  mkdir -p "$work"
  dict=()
  [ -f "tests/fuzz/$t.dict" ] && dict=(-dict="tests/fuzz/$t.dict")
  log=$build/logs/$t.log
  # OpenImageIO's leak (tests/fuzz/lsan.supp) is only recognised with the slow unwinder: the
  # fast one stops at libstdc++, which has no frame pointers.
  unwind=""
  [ "$t" = displacement ] && unwind=":fast_unwind_on_malloc=0"
  # -timeout: one input that takes 10 s is a hang; -rss_limit_mb: one that takes 2 GiB a leak or
  # an unbounded allocation. Both are failures, as a crash is.
  set +e
  ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1$unwind \
  LSAN_OPTIONS=suppressions=$PWD/tests/fuzz/lsan.supp:print_suppressions=0 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    "$build/tests/fuzz/fuzz_$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -max_len=262144 -print_final_stats=1 -artifact_prefix="$build/crashes/$t-" "${dict[@]}" \
    "$work" "$seeds" > "$log" 2>&1
  rc=$?
  set -e
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  eps=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  ft=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  corpus=$(find "$work" -type f | wc -l)
  if [ "$rc" -eq 0 ]; then result=ok; else result="FAILED (exit $rc)"; fi
  printf '| %s | %s | %s | %s | %s | %s | %s |\n' "$t" "${runs:-?}" "${eps:-?}" "${cov:-?}" \
    "${ft:-?}" "$corpus" "$result"
  if [ "$rc" -ne 0 ]; then
    echo "fuzz_$t failed; its log ($log) ends:" >&2
    tail -40 "$log" >&2
    echo "reproducer(s): $(ls "$build/crashes/$t-"* 2>/dev/null | tr '\n' ' ')" >&2
    status=1
    break
  fi
done
exit $status
