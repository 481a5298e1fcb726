#!/usr/bin/env bash
# ctest install.consumer: installs the build into a prefix, checks what went where, runs the
# installed command away from the source tree, then builds tests/install/consumer against the
# prefix twice — through find_package(Metamer) and through `pkg-config metamer` — and checks
# that both measure the virtual printer's patches exactly as the installed `metamer simulate`
# does, and the white and black as docs/virtual-printer.md states them.
#   usage: run.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$(cd "$1" && pwd)
src=$(cd "$2" && pwd)
# A fixed folder under the build tree (not mktemp), so ccache finds the consumer's objects.
work=$build/install-test
rm -rf "$work"
mkdir -p "$work"
prefix=$work/prefix
fail() { echo "install test: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$prefix" >/dev/null

# What goes where (docs/install.md).
for f in bin/metamer share/metamer/printers/j750.json share/metamer/printers/j5.json \
         include/metamer/core/Version.h; do
    [[ -f $prefix/$f ]] || fail "$f is not installed"
done
for page in "$src"/docs/man/*.1; do
    [[ -f $prefix/share/man/man1/$(basename "$page") ]] || fail "man page $(basename "$page") missing"
done
(cd "$src/pipeline/include" && find metamer -name '*.h') | while read -r header; do
    [[ -f $prefix/include/$header ]] || fail "header $header is not installed"
done
library=$(find "$prefix" -name libmetamer.a)
pc=$(find "$prefix" -name metamer.pc)
config=$(find "$prefix" -name MetamerConfig.cmake)
[[ -n $library && -n $pc && -n $config ]] || fail "library, metamer.pc or MetamerConfig.cmake missing"

# The installed command works from its prefix alone: run it elsewhere, on its installed printers.
cd "$work"
metamer=$prefix/bin/metamer
version=$("$metamer" --version)
[[ $version == "metamer "* ]] || fail "metamer --version said '$version'"
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n' > tetra.obj
"$metamer" print tetra.obj --dry-run --printer "$prefix/share/metamer/printers/j5.json" \
    -o job.gcvf > plan.txt || fail "installed metamer print --dry-run failed"
# Three patches (tones 0..100): the white and the black of the docs' table, and a mixed one.
patches=(0 0 0 0 0   0 0 0 100 0   69.79 79.21 56.46 36.16 20.24)
{
    printf 'CTI1\nCOLOR_REP\t"CMYK"\nNUMBER_OF_FIELDS\t6\nNUMBER_OF_SETS\t3\n'
    printf 'BEGIN_DATA_FORMAT\n SAMPLE_ID\tCMYK_C\tCMYK_M\tCMYK_Y\tCMYK_K\tGAMMA\n'
    printf 'END_DATA_FORMAT\nBEGIN_DATA\n'
    printf ' %s\t%s\t%s\t%s\t%s\t%s\n' 1 "${patches[@]:0:5}" 2 "${patches[@]:5:5}" \
        3 "${patches[@]:10:5}"
    printf 'END_DATA\n'
} > patches.ti1
"$metamer" simulate patches.ti1 -o patches.ti3 2>/dev/null
awk '/^END_DATA$/{on=0} on{print $7, $8, $9, $10, $11, $12, $13} /^BEGIN_DATA$/{on=1}' \
    patches.ti3 > simulate.txt
[[ $(wc -l < simulate.txt) == 3 ]] || fail "metamer simulate wrote no 3 patches"

# Checks one consumer build: its version, its measurements, and (CMake build) a mesh read.
check() {
    local consumer=$1 how=$2
    [[ $("$consumer" version) == "${version#metamer } Stratasys J750" ]] ||
        fail "$how: consumer version says '$("$consumer" version)', metamer says '$version'"
    "$consumer" measure "${patches[@]}" > "measure-$how.txt"
    diff simulate.txt "measure-$how.txt" >&2 ||
        fail "$how: the library's measurements differ from metamer simulate's"
    # docs/virtual-printer.md, "What it gives": white γ = 0 and black γ = 0.
    local docs=$'95.0 -0.5 0.9 0.786\n21.4 -0.3 -1.2 0.960'
    [[ $(awk 'NR <= 2 {printf "%.1f %.1f %.1f %.3f\n", $4, $5, $6, $7}' "measure-$how.txt") \
       == "$docs" ]] || fail "$how: white and black differ from docs/virtual-printer.md"
}

launcher=()
if command -v ccache >/dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
cmake -S "$src/tests/install/consumer" -B consumer-cmake -DCMAKE_PREFIX_PATH="$prefix" \
    "${launcher[@]}" > consumer-cmake.log 2>&1 || { cat consumer-cmake.log >&2; fail "configure failed"; }
grep -q "^Metamer_DIR:PATH=$prefix/" consumer-cmake/CMakeCache.txt ||
    fail "find_package(Metamer) found another installation"
cmake --build consumer-cmake > consumer-build.log 2>&1 ||
    { cat consumer-build.log >&2; fail "the consumer does not build against the package"; }
check consumer-cmake/consumer cmake
[[ $(consumer-cmake/consumer mesh tetra.obj) == "4 4" ]] ||
    fail "the consumer read tetra.obj through Metamer::plugins as '$(consumer-cmake/consumer mesh tetra.obj)'"

# pkg-config: the same program, compiled by hand.
flags=$(PKG_CONFIG_PATH=$(dirname "$pc") pkg-config --cflags --libs metamer) ||
    fail "pkg-config metamer failed"
cxx=${CXX:-c++}
if command -v ccache >/dev/null; then cxx="ccache $cxx"; fi
# shellcheck disable=SC2086 # the flags are words
$cxx -std=c++17 "$src/tests/install/consumer/main.cc" $flags -o consumer-pc 2> consumer-pc.log ||
    { cat consumer-pc.log >&2; fail "the consumer does not build with pkg-config metamer"; }
check ./consumer-pc pkg-config
echo "install test: $prefix holds a working installation (CMake package and metamer.pc)"
