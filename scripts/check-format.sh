#!/usr/bin/env bash
# Checks that every tracked C++ source is formatted as .clang-format says (clang-format 14,
# Debian's): prints the offending lines and exits 1 if one is not. Exit 77 without clang-format.
# To format: clang-format -i $(git ls-files '*.cc' '*.h').
set -euo pipefail
cd "$(dirname "$0")/.."
command -v clang-format >/dev/null || { echo "clang-format not installed"; exit 77; }
if git rev-parse --git-dir >/dev/null 2>&1; then
    mapfile -t files < <(git ls-files '*.cc' '*.h')
else
    mapfile -t files < <(find pipeline plugins vdbtools tests bench -name '*.cc' -o -name '*.h')
fi
clang-format --dry-run -Werror "${files[@]}"
echo "check-format: ${#files[@]} files formatted"
