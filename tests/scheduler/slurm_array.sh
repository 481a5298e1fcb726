#!/usr/bin/env bash
# The Slurm flow of docs/shards.md, for real: starts munged (if it is not running), slurmctld
# and slurmd on this machine with a temporary slurm.conf (SLURM_CONF, nothing under
# /etc/slurm), writes the sbatch script with `metamer print --dry-run --shards 3 --sbatch`,
# runs it as a job array, requeues one task while it runs (Slurm kills it and runs it
# again), merges the parts and compares the bytes with a single run. Stops what it started.
#
# usage: slurm_array.sh METAMER SCENE.json [SIZE_MM]
# Exit 0: passed; 77: skipped (not root, or slurm-wlm / munge missing); else failed.
set -euo pipefail
metamer=$(realpath "$1")
scene=$(realpath "$2")
size=${3:-4}

skip() { echo "slurm_array: SKIPPED: $*"; exit 77; }
fail() { echo "slurm_array: FAILED: $*" >&2; exit 1; }
[ "$(id -u)" = 0 ] || skip "it must run as root (it starts munged, slurmctld and slurmd)"
for c in munged munge unmunge slurmctld slurmd sbatch squeue scontrol sinfo runuser timeout; do
    command -v "$c" >/dev/null || skip "$c is missing (scripts/setup.sh installs slurm-wlm and munge)"
done

work=$(mktemp -d /tmp/metamer-slurm-XXXXXX)
started_munge=0
cleanup() {
    set +e
    for d in slurmd slurmctld; do
        [ -s "$work/$d.pid" ] && kill "$(cat "$work/$d.pid" 2>/dev/null)" 2>/dev/null
    done
    # Let them go (and any slurmstepd with them) before the folder does.
    for _ in $(seq 50); do
        alive=0
        for d in slurmd slurmctld; do
            [ -s "$work/$d.pid" ] && kill -0 "$(cat "$work/$d.pid" 2>/dev/null)" 2>/dev/null && alive=1
        done
        [ $alive = 0 ] && break
        sleep 0.1
    done
    if [ $started_munge = 1 ] && [ -s /run/munge/munged.pid ]; then
        kill "$(cat /run/munge/munged.pid)" 2>/dev/null
    fi
    if [ "${KEEP:-0}" = 1 ]; then echo "slurm_array: kept $work"; else rm -rf "$work"; fi
}
trap cleanup EXIT
trap 'exit 1' INT TERM

# munge: a key of 1024 random bytes, its folders owned by munge, the daemon as munge.
if ! timeout 5 bash -c 'munge -n | unmunge' >/dev/null 2>&1; then
    mkdir -p /etc/munge /run/munge /var/lib/munge /var/log/munge
    if [ ! -s /etc/munge/munge.key ]; then
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    fi
    chown munge:munge /etc/munge /etc/munge/munge.key /run/munge /var/lib/munge /var/log/munge
    chmod 0400 /etc/munge/munge.key
    chmod 0700 /etc/munge
    runuser -u munge -- munged
    started_munge=1
    timeout 10 bash -c 'until munge -n | unmunge >/dev/null 2>&1; do sleep 0.2; done' ||
        fail "munged did not start"
fi

host=$(hostname -s)
memory=$(awk '/^MemTotal:/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)  # MB, below the total
mkdir -p "$work/state" "$work/spool" "$work/job"
cat > "$work/slurm.conf" <<CONF
ClusterName=metamer-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
ReturnToService=2
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=$memory State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$work/slurm.conf
slurmctld -c
slurmd
timeout 30 bash -c "until sinfo -h -o %T 2>/dev/null | grep -q idle; do sleep 0.3; done" || {
    tail -n 20 "$work/slurmctld.log" "$work/slurmd.log" >&2
    fail "the node did not come up idle"
}

cd "$work/job"
common=("$scene" --size "$size")
"$metamer" print "${common[@]}" -q --dry-run --shards 3 --sbatch job.sbatch -o job.gcvf
grep -q -- '--array=0-2' job.sbatch || fail "the script has no 3-task array"

# Submit; requeue task 1 while it runs (Slurm kills it and starts it again).
job=$(sbatch --parsable job.sbatch) || fail "sbatch refused the script"
job=${job%%;*}
requeued=0
deadline=$((SECONDS + ${TIMEOUT:-120}))
while [ $SECONDS -lt $deadline ]; do
    state=$(squeue -h -r -j "$job" -o '%i %t' 2>/dev/null | awk -v t="${job}_1" '$1 == t {print $2}')
    if [ "$state" = R ]; then
        scontrol requeue "${job}_1" && requeued=1
        break
    fi
    # Task 1 already done: requeue the finished task, which runs it again all the same.
    if [ -z "$state" ] && [ -f part-1.gcvf ]; then
        scontrol requeue "${job}_1" && requeued=1
        break
    fi
    sleep 0.1
done
[ $requeued = 1 ] || fail "could not requeue task 1"
# Slurm holds a requeued job back for a while (its BeginTime): once the task is pending
# again, let it start now.
for _ in $(seq 150); do
    state=$(squeue -h -r -j "$job" -o '%i %t' 2>/dev/null | awk -v t="${job}_1" '$1 == t {print $2}')
    if [ "$state" = PD ]; then
        scontrol update JobId="${job}_1" StartTime=now && break
    fi
    [ -z "$state" ] && [ -f part-1.gcvf ] && break
    sleep 0.2
done
until [ -z "$(squeue -h -j "$job" 2>/dev/null)" ]; do
    [ $SECONDS -lt $deadline ] || { squeue >&2; fail "the array did not finish in time"; }
    sleep 0.3
done
restarts=$(scontrol show job "${job}_1" 2>/dev/null | grep -o 'Restarts=[0-9]*' || true)
[ "$restarts" = Restarts=1 ] || fail "task 1 was not run again after the requeue (${restarts:-no record})"
for i in 0 1 2; do
    [ -f "part-$i.gcvf" ] || { cat slurm-*.out >&2 || true; fail "part-$i.gcvf is missing"; }
done
"$metamer" merge -q part-*.gcvf -o job.gcvf
"$metamer" print "${common[@]}" -q -o single.gcvf
cmp job.gcvf single.gcvf || fail "the merged job differs from the single run"
echo "slurm_array: 3 shards as a Slurm array (one requeued), merged = single run ($(stat -c %s job.gcvf) bytes)"
