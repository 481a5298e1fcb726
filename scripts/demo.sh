#!/usr/bin/env bash
# Sets up (scripts/setup.sh) and runs the main job: `metamer print` on the bundled default scene
# (a translucent Spot with an opaque textured Blub inside) with the default profile, writing a
# GrabCAD Voxel Print job to out/default.gcvf, its run report, and a summary.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
mkdir -p out
build/vdbtools/metamer print scenes/default/scene.json -o out/default.gcvf \
    --report out/default-report.json
echo "demo: wrote out/default.gcvf ($(du -h out/default.gcvf | cut -f1)); run report out/default-report.json" >&2
