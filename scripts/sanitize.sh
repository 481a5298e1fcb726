#!/usr/bin/env bash
# The sanitizer build: build-asan (SANITIZE_BUILD to change), the library, the metamer command
# and the libFuzzer harnesses of tests/fuzz, compiled with clang, AddressSanitizer,
# UndefinedBehaviorSanitizer (every report fatal at run time, halt_on_error=1, so that
# tests/fuzz/ubsan.supp can name the few third-party false positives), libstdc++'s bounds assertions
# (_GLIBCXX_ASSERTIONS) and libFuzzer's coverage instrumentation (so that the harnesses and the
# tests share one build).
#
#   scripts/sanitize.sh --build          configure and build it (ctest sanitize.build)
#   scripts/sanitize.sh --tests TESTS    run the reduced CLI test set of the test binary TESTS on
#                                        the sanitizer build's command (ctest sanitize.cli)
#   scripts/sanitize.sh [MESH…]          build, then print every mesh given (default: the test
#                                        meshes and every bundled scene) with it
# Exit 77 where clang is not installed (ctest: skipped). Any sanitizer report fails.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
out=${SANITIZE_BUILD:-$root/build-asan}
mode=mesh
case "${1:-}" in
--build) mode=build; shift ;;
--tests) mode=tests; shift ;;
esac

if ! command -v clang++ >/dev/null; then
    echo "sanitize: clang++ not found (apt-get install clang libclang-rt-14-dev); skipped" >&2
    exit 77
fi

# OpenImageIO 2.4 deletes its TextureSystem through the wrong type (see vdbtools/Allocator.cc),
# and the executable's operator delete is free(): neither is ours to report. Leaks are the fuzz
# harnesses' concern (tests/fuzz/lsan.supp); the command's caches live until exit.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=0:new_delete_type_mismatch=0:alloc_dealloc_mismatch=0:abort_on_error=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1:suppressions=$root/tests/fuzz/ubsan.supp}

build() {
    # Recoverable checks, made fatal by halt_on_error=1: a fatal check could not be suppressed.
    local flags="-fsanitize=address,undefined -fsanitize=fuzzer-no-link"
    flags+=" -fno-omit-frame-pointer -D_GLIBCXX_ASSERTIONS"
    local launcher=()
    if command -v ccache >/dev/null; then
        launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
    fi
    # -O1 with line tables: readable traces, and about half the compile time of -O2 -g.
    cmake -S . -B "$out" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
        "${launcher[@]}" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only -DNDEBUG" \
        -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
        -DMETAMER_BENCHMARKS=OFF -DMETAMER_FUZZ=ON >/dev/null
    cmake --build "$out" -j"$(nproc)" --target metamer metamer_fuzzers
}

if [ $mode = build ]; then
    build
    exit
fi

metamer="$out/vdbtools/metamer"
if [ ! -x "$metamer" ]; then
    if [ $mode = tests ]; then
        echo "sanitize: $metamer not built (run scripts/sanitize.sh --build); skipped" >&2
        exit 77
    fi
    build
fi

if [ $mode = tests ]; then
    tests=$1
    # One test or more per tool: voxelize, info, distance, separate, halftone, export, print,
    # merge, layout, proof, and chart, simulate, profile (in the full-disk test, which also
    # runs distance, export, separate and info on failing writes); every mesh and scene
    # reader on real and hostile files. About 70 s in the Release build. Not here: tests that
    # cap the address space (ASan reserves terabytes of it) or time a run.
    filter=$(tr -d ' \n' <<'LIST'
CliTest.VoxelizeCubeWithReportAndInfo:CliTest.SameCubeInEveryTextFormat:
CliTest.RealMeshesFromTestData:CliTest.InterruptWhileWritingRemovesTheTemporary:
FormatsCli.*:DistanceCli.VolumeHasDistanceOnEveryOwnedVoxel:
SeparateCli.SliceStackTonesEqualTheSeparatorOnEachPixel:
HalftoneCli.SurfaceVolumeThreadsSlicesAndStacksAgree:
ExportCli.GcvfFromStackAndVdbAreEqualAndThreadIndependent:PrintCli.LayersEqualTheChainedTools:
ShardsCli.MergedShardsEqualASingleRunByteForByte:LayoutTest.CommandRefusalsLeaveNoOutput:
ProofCli.RendersAVdbAndAStackTheSameForAnyThreadCount:
FaultsCli.AFullDiskFailsEveryOutputKindAndLeavesNothing:
FaultsCli.TemporariesOfKilledRunsAreRemovedByTheNextRun
LIST
)
    log=$(mktemp)
    trap 'rm -f "$log"' EXIT
    rc=0
    METAMER_TEST_BINARY="$metamer" "$tests" --gtest_filter="$filter" 2>&1 | tee "$log" || rc=$?
    if grep -qE 'ERROR: AddressSanitizer|runtime error:|Assertion .* failed' "$log"; then
        echo "sanitize: a sanitizer or assertion report (above)" >&2
        exit 1
    fi
    exit $rc
fi

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
inputs=("$@")
if [ ${#inputs[@]} -eq 0 ]; then
    while IFS= read -r f; do inputs+=("$f"); done < <(
        find "$root/tests/data/meshes" -type f \
            \( -iname '*.obj' -o -iname '*.ply' -o -iname '*.glb' -o -iname '*.gltf' \
               -o -iname '*.stl' -o -iname '*.off' \) 2>/dev/null | sort)
    for s in scenes/*/scene.json; do inputs+=("$root/$s"); done
fi

failed=0
for f in "${inputs[@]}"; do
    rc=0
    "$metamer" print "$f" --size 15 -o "$work/job.gcvf" -q 2>"$work/err" || rc=$?
    # Exit 1 with a message is a refusal (e.g. a flat mesh: nothing to print); anything the
    # sanitizer or an assertion says, or another exit status, is a failure.
    if grep -q -E 'AddressSanitizer|runtime error:|Assertion' "$work/err" || { [ $rc -ne 0 ] && [ $rc -ne 1 ]; }; then
        echo "FAIL ($rc): $f"
        head -40 "$work/err"
        failed=1
        break
    fi
    echo "ok ($rc): $f"
done
exit $failed
