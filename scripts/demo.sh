#!/usr/bin/env bash
# Sets up (scripts/setup.sh) and runs the main job on the bundled default scene:
# the voxelized surface of scenes/default, written to out/default-surface.vdb, and its summary.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
mkdir -p out
build/vdbtools/metamer voxelize scenes/default/scene.json -o out/default-surface.vdb \
    --report out/default-report.json
build/vdbtools/metamer info out/default-surface.vdb
