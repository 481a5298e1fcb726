#!/usr/bin/env bash
# The GNU parallel flow of docs/shards.md on this machine: the shard ranges from
# `metamer print --dry-run --shards 3`, one `metamer print --slices` per range run by
# parallel (here on localhost; on hosts with `--sshlogin`), then merge, compared with a
# single run byte for byte.
#
# usage: parallel_hosts.sh METAMER SCENE.json [SIZE_MM]
# Exit 0: passed; 77: skipped (GNU parallel missing); else failed.
set -euo pipefail
metamer=$(realpath "$1")
scene=$(realpath "$2")
size=${3:-4}
command -v parallel >/dev/null && parallel --version 2>/dev/null | grep -q 'GNU parallel' || {
    echo "parallel_hosts: SKIPPED: GNU parallel is missing (scripts/setup.sh installs it)"
    exit 77
}
work=$(mktemp -d /tmp/metamer-parallel-XXXXXX)
trap 'rm -rf "$work"' EXIT
cd "$work"
"$metamer" print "$scene" --size "$size" --dry-run --shards 3 -o job.gcvf > plan.txt
awk '$1 ~ /^[0-9]+$/ {print $1, $2}' plan.txt > shards.txt
[ "$(wc -l < shards.txt)" = 3 ] || { cat plan.txt >&2; echo "parallel_hosts: FAILED: no 3 shards" >&2; exit 1; }
# On real hosts: parallel --sshlogin 4/host1,4/host2 --workdir "$PWD" ... (a shared folder).
timeout 300 parallel --will-cite --colsep ' ' -j 2 --halt now,fail=1 \
    "$metamer" print "$scene" --size "$size" -q --slices {2} -o part-{1}.gcvf :::: shards.txt
"$metamer" merge -q part-*.gcvf -o job.gcvf
"$metamer" print "$scene" --size "$size" -q -o single.gcvf
cmp job.gcvf single.gcvf || { echo "parallel_hosts: FAILED: merged job differs" >&2; exit 1; }
echo "parallel_hosts: 3 shards by GNU parallel, merged = single run ($(stat -c %s job.gcvf) bytes)"
