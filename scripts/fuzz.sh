#!/usr/bin/env bash
# Runs the libFuzzer harnesses of tests/fuzz, built by scripts/sanitize.sh --build into the
# sanitizer build (build-asan, or SANITIZE_BUILD): clang, ASan + UBSan, the whole library
# instrumented.
#   scripts/fuzz.sh                 each harness for 1 hour (FUZZ_SECONDS to change), one at a time
#   scripts/fuzz.sh --ci [NAME…]    each harness (or those named) for a fixed number of inputs
#                                   (ciRuns below, or FUZZ_RUNS) from seed 1 on its corpus, so
#                                   that CI's run is the same every time (ctest fuzz.short.NAME,
#                                   which needs the build: ctest sanitize.build)
#   scripts/fuzz.sh NAME [ARGS...]  one harness with libFuzzer's own arguments
# Harnesses: vdb cgats obj ply off stl gltf wrl 3mf scene printer icc stack.
# Corpora live in tests/fuzz/corpus/NAME (seeds from tests/data), dictionaries in
# tests/fuzz/dict/NAME.dict; new inputs found by long runs go to BUILD/fuzz-corpus/NAME, crashes
# to BUILD/fuzz-crashes/. A crash found: fix it, and add the input to
# tests/fuzz/regressions/NAME/ (every run replays those first).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
out=${SANITIZE_BUILD:-$root/build-asan}
all=(vdb cgats obj ply off stl gltf wrl 3mf scene printer icc stack)
ci=0
if [ "${1:-}" = "--ci" ]; then ci=1; shift; fi
if ! command -v clang++ >/dev/null; then
    echo "fuzz: clang++ not found (apt-get install clang libclang-rt-14-dev); skipped" >&2
    exit 77
fi
if [ $ci = 1 ]; then
    # CI builds once (ctest sanitize.build); a missing build there is a skip, not a rebuild.
    if [ ! -x "$out/tests/fuzz/fuzz_vdb" ]; then
        echo "fuzz: $out has no harnesses (scripts/sanitize.sh --build); skipped" >&2
        exit 77
    fi
else
    SANITIZE_BUILD=$out bash scripts/sanitize.sh --build >/dev/null
fi
# OpenVDB, TBB and OpenImageIO keep some allocations for the process' lifetime: no leak reports
# for those (tests/fuzz/lsan.supp).
export ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1:new_delete_type_mismatch=0:alloc_dealloc_mismatch=0
export LSAN_OPTIONS=suppressions=$root/tests/fuzz/lsan.supp
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1:suppressions=$root/tests/fuzz/ubsan.supp

# CI's inputs per harness: about 10 s each on the 2-core development machine (the slow readers,
# VDB and 3MF at 100-150 exec/s, get fewer), 13 harnesses in about 2 minutes of CPU.
ciRuns() {
    case $1 in
    vdb) echo 600 ;;
    3mf) echo 1200 ;;
    cgats) echo 5000 ;;
    *) echo 20000 ;;
    esac
}

run() {
    local name=$1 seconds=$2
    shift 2
    local bin=$out/tests/fuzz/fuzz_$name corpus=$out/fuzz-corpus/$name
    mkdir -p "$corpus" "$out/fuzz-crashes"
    # Replay the kept regressions first: each must run without a finding.
    if [ -d "tests/fuzz/regressions/$name" ] && [ -n "$(ls -A "tests/fuzz/regressions/$name")" ]; then
        "$bin" -rss_limit_mb=2048 -timeout=10 "tests/fuzz/regressions/$name"/*
    fi
    "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
        -max_len=262144 -dict="tests/fuzz/dict/$name.dict" \
        -artifact_prefix="$out/fuzz-crashes/$name-" -print_final_stats=1 \
        "$@" "$corpus" "tests/fuzz/corpus/$name" 2>&1 | tee "$out/fuzz-$name.log" |
        grep -E "^(#[0-9]+.*DONE|stat::|==[0-9]+==|SUMMARY)" || true
    if grep -qE "^==[0-9]+==ERROR|SUMMARY: |deadly signal|Test unit written|runtime error:" \
        "$out/fuzz-$name.log"; then
        echo "fuzz: $name found a problem; see $out/fuzz-$name.log and $out/fuzz-crashes/" >&2
        return 1
    fi
}

if [ $ci = 0 ] && [ $# -gt 0 ]; then
    name=$1
    shift
    run "$name" "${FUZZ_SECONDS:-3600}" "$@"
    exit
fi
names=("$@")
[ ${#names[@]} -gt 0 ] || names=("${all[@]}")
status=0
for h in "${names[@]}"; do
    if [ $ci = 1 ]; then
        # A fresh corpus folder: what an earlier run found must not change this run's inputs.
        rm -rf "$out/fuzz-corpus/$h"
        run "$h" 600 -seed=1 -runs="${FUZZ_RUNS:-$(ciRuns "$h")}" || status=1
    else
        run "$h" "${FUZZ_SECONDS:-3600}" || status=1
    fi
done
exit $status
