#!/usr/bin/env bash
# Regenerates docs/man/ from the tools' own option tables (metamer help --man TOOL), so the
# manual pages cannot drift from the parser. tests/docs/TestManPages.cc checks they are current.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-build/vdbtools/metamer}
mkdir -p docs/man
for tool in $("$bin" help | awk '/^Tools:/{on=1; next} on && NF {print $1}'); do
    "$bin" help --man "$tool" > "docs/man/metamer-$tool.1"
done
ls docs/man
