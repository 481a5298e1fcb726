#!/usr/bin/env bash
# Builds the libFuzzer harnesses of tests/fuzz with clang (ASan + UBSan) and runs them.
#   scripts/fuzz.sh                 each harness for 1 hour (FUZZ_SECONDS to change), 2 jobs
#   scripts/fuzz.sh --ci            each harness for FUZZ_RUNS inputs (default 2000) from a fixed
#                                   seed on its corpus, so that CI's run is the same every time
#                                   (ctest: fuzz.short)
#   scripts/fuzz.sh NAME [ARGS...]  one harness (vdb, cgats) with libFuzzer's own arguments
# Corpora live in tests/fuzz/corpus/NAME (seeds from tests/data); new inputs found by long runs
# go to build-fuzz/corpus/NAME, crashes to build-fuzz/crashes/. A crash found: fix it, and add
# the input to tests/fuzz/regressions/NAME/ (every run replays those first).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
out=${FUZZ_BUILD:-$root/build-fuzz}
ci=0
if [ "${1:-}" = "--ci" ]; then ci=1; shift; fi
harnesses=(vdb cgats)
if ! command -v clang++ >/dev/null; then
    echo "fuzz: clang++ not found (apt-get install clang libclang-rt-14-dev)" >&2
    exit 77
fi
cmake -S tests/fuzz -B "$out" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
    ${CMAKE_CXX_COMPILER_LAUNCHER:+-DCMAKE_CXX_COMPILER_LAUNCHER=$CMAKE_CXX_COMPILER_LAUNCHER} \
    >/dev/null
cmake --build "$out" -j"$(nproc)" >/dev/null
# OpenVDB and TBB keep some allocations for the process' lifetime: no leak reports for those.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$root/tests/fuzz/lsan.supp}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

run() {
    local name=$1 seconds=$2
    shift 2
    local corpus=$out/corpus/$name
    mkdir -p "$corpus" "$out/crashes"
    # Replay the kept regressions first: each must run without a crash.
    if [ -d "tests/fuzz/regressions/$name" ] && [ -n "$(ls -A "tests/fuzz/regressions/$name")" ]; then
        "$out/fuzz_$name" -rss_limit_mb=2048 "tests/fuzz/regressions/$name"/*
    fi
    "$out/fuzz_$name" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
        -max_len=262144 -dict="tests/fuzz/dict/$name.dict" \
        -artifact_prefix="$out/crashes/$name-" -print_final_stats=1 \
        "$@" "$corpus" "tests/fuzz/corpus/$name" 2>&1 | tee "$out/$name.log" |
        grep -E "^(#[0-9]+.*DONE|stat::|==[0-9]+==|SUMMARY)" || true
    if grep -qE "^==[0-9]+==ERROR|SUMMARY: |deadly signal|Test unit written" "$out/$name.log"; then
        echo "fuzz: $name found a problem; see $out/$name.log and $out/crashes/" >&2
        return 1
    fi
}

if [ $# -gt 0 ]; then
    name=$1
    shift
    run "$name" "${FUZZ_SECONDS:-3600}" "$@"
    exit
fi
status=0
for h in "${harnesses[@]}"; do
    if [ $ci = 1 ]; then
        run "$h" "${FUZZ_SECONDS:-600}" -seed=1 -runs="${FUZZ_RUNS:-2000}" || status=1
    else
        run "$h" "${FUZZ_SECONDS:-3600}" -jobs=2 -workers=2 || status=1
    fi
done
exit $status
