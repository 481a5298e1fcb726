#!/usr/bin/env bash
# Builds metamer with AddressSanitizer and libstdc++'s bounds assertions (build-asan/) and
# prints every mesh given (default: the shared third-party meshes beside the checkout) and
# every bundled scene with it. Slow (a full build, then ~3x run times), so not part of the
# tests; run it after changes to memory handling. Exits non-zero on the first report.
#
# usage: bash scripts/sanitize.sh [MESH…]
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS="-fsanitize=address -fno-omit-frame-pointer -D_GLIBCXX_ASSERTIONS" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address" \
    -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address" >/dev/null
cmake --build build-asan -j"$(nproc)" --target metamer
# OpenImageIO 2.4 deletes its TextureSystem through the wrong type (see vdbtools/Allocator.cc),
# and the executable's operator delete is free(): neither is ours to report.
export ASAN_OPTIONS=detect_leaks=0:new_delete_type_mismatch=0:alloc_dealloc_mismatch=0
metamer="$root/build-asan/vdbtools/metamer"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

inputs=("$@")
if [ ${#inputs[@]} -eq 0 ]; then
    while IFS= read -r f; do inputs+=("$f"); done < <(
        find "$root/../shared/data/meshes" "$root/tests/data/meshes" -type f \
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
    if grep -q -E 'AddressSanitizer|Assertion' "$work/err" || { [ $rc -ne 0 ] && [ $rc -ne 1 ]; }; then
        echo "FAIL ($rc): $f"
        head -40 "$work/err"
        failed=1
        break
    fi
    echo "ok ($rc): $f"
done
exit $failed
