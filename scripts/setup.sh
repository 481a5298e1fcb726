#!/usr/bin/env bash
# Installs Metamer's build dependencies (Debian 12 packages) and builds it in build/.
# Run as root on a fresh Debian 12 machine. Safe to run again: it only installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
    build-essential cmake pkg-config
    libopenvdb-dev libboost-iostreams-dev libopenmesh-dev libopenimageio-dev libtbb-dev
    libglm-dev liblcms2-dev libtinygltf-dev nlohmann-json3-dev libfmt-dev libgtest-dev
    libzip-dev libminizip-dev zlib1g-dev libexpat1-dev libjemalloc-dev libopenvdb-tools python3-numpy python3-scipy argyll icc-profiles-free
    nettle-dev slurm-wlm munge parallel
    clang libclang-rt-14-dev clang-format
)
missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    echo "setup: installing ${missing[*]}" >&2
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

jobs=$(nproc)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release ${METAMER_CMAKE_ARGS:-} >/dev/null
cmake --build build -j"$jobs"
echo "setup: built build/vdbtools/metamer" >&2
