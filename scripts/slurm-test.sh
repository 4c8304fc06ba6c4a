#!/usr/bin/env bash
# The Slurm system test: a real one-node Slurm cluster on this machine runs the job files
# `bikeloop sweep --emit slurm` prints (a 4-task job array of a 40-run sweep and a merge
# job that depends on it), and the merged sweep.csv must be the bytes of the same sweep run
# unsharded here. Exit 0 = pass.
#
# Usage: scripts/slurm-test.sh [BIKELOOP]   (or BIKELOOP=path; default: the newer of
# $CARGO_TARGET_DIR/{release,debug}/bikeloop). Needs root on Debian: it installs slurm-wlm
# and munge with apt-get when they are missing (about 15 s). Everything else lives in one
# temporary folder: munged, slurmctld and slurmd run in the foreground from there with a
# minimal slurm.conf on free ports, and the EXIT trap cancels the jobs, stops the three
# daemons it started (by their pids) and removes the folder, whatever happened. The recipe
# and its gotchas: ../shared/notes/slurm-one-node.md.
set -euo pipefail
cd "$(dirname "$0")/.."
T0=$(date +%s.%N)
elapsed() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f s", b - a }'; }

BIKELOOP=${1:-${BIKELOOP:-}}
if [ -z "$BIKELOOP" ]; then
    target=${CARGO_TARGET_DIR:-target}
    for candidate in "$target/release/bikeloop" "$target/debug/bikeloop"; do
        if [ -x "$candidate" ] && { [ -z "$BIKELOOP" ] || [ "$candidate" -nt "$BIKELOOP" ]; }; then
            BIKELOOP=$candidate
        fi
    done
fi
if [ -z "$BIKELOOP" ] || [ ! -x "$BIKELOOP" ]; then
    echo "slurm-test: no bikeloop binary: build one (cargo build) or pass its path" >&2
    exit 1
fi
BIKELOOP=$(realpath "$BIKELOOP")
echo "slurm-test: $BIKELOOP"

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
    if [ "$(id -u)" != 0 ]; then
        echo "slurm-test: slurm-wlm and munge are not installed and this is not root" >&2
        exit 1
    fi
    T=$(date +%s.%N)
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
    echo "slurm-test: installed slurm-wlm and munge in $(elapsed "$T")"
fi

TMP=$(mktemp -d)
chmod 711 "$TMP" # munged wants o+x on every folder above its socket
mkdir -m 711 "$TMP/munge"
mkdir "$TMP/state" "$TMP/spool" "$TMP/log" "$TMP/jobs"
export SLURM_CONF=$TMP/slurm.conf # sinfo, sbatch, scontrol and the jobs read it
MUNGE_PID='' CTLD_PID='' SLURMD_PID=''
teardown() {
    local status=$?
    set +e
    if [ -n "$CTLD_PID" ]; then
        scancel -u root 2>/dev/null # shutdown does not stop running jobs
        for _ in $(seq 50); do [ -z "$(squeue -h 2>/dev/null)" ] && break; sleep 0.2; done
        scontrol shutdown >/dev/null 2>&1 # stops slurmctld and slurmd
        for _ in $(seq 50); do
            kill -0 "$CTLD_PID" 2>/dev/null || { [ -n "$SLURMD_PID" ] && kill -0 "$SLURMD_PID" 2>/dev/null; } || break
            sleep 0.2
        done
    fi
    for pid in $SLURMD_PID $CTLD_PID $MUNGE_PID; do kill "$pid" 2>/dev/null; done
    wait 2>/dev/null
    if [ "$status" != 0 ]; then
        for log in "$TMP"/log/* "$TMP"/jobs/study/logs/*; do
            [ -f "$log" ] && { echo "--- $log"; tail -n 20 "$log"; }
        done
    fi
    rm -rf "$TMP"
    echo "slurm-test: $([ "$status" = 0 ] && echo PASS || echo FAIL) in $(elapsed "$T0") (teardown included)"
}
trap teardown EXIT

# Two free ports: another cluster on this host (or a packaged slurmctld) may hold 6817/6818.
port_is_free() { ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
CTLD_PORT='' SLURMD_PORT=''
for _ in $(seq 50); do
    p=$((20000 + RANDOM % 20000))
    if port_is_free "$p" && port_is_free "$((p + 1))"; then CTLD_PORT=$p SLURMD_PORT=$((p + 1)); break; fi
done
[ -n "$CTLD_PORT" ] || { echo "slurm-test: no two free ports" >&2; exit 1; }

T=$(date +%s.%N)
mungekey --create --keyfile="$TMP/munge/munge.key"
munged -F --key-file="$TMP/munge/munge.key" --socket="$TMP/munge/munge.socket" \
    --pid-file="$TMP/munge/munged.pid" --log-file="$TMP/munge/munged.log" \
    --seed-file="$TMP/munge/munged.seed" 2>"$TMP/log/munged.stderr" &
MUNGE_PID=$!
for _ in $(seq 50); do [ -S "$TMP/munge/munge.socket" ] && break; sleep 0.1; done
[ -S "$TMP/munge/munge.socket" ] || { echo "slurm-test: munged did not start" >&2; exit 1; }

HOST=$(hostname -s)
cat >"$SLURM_CONF" <<EOF
ClusterName=bikeloop-ci
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$TMP/munge/munge.socket
StateSaveLocation=$TMP/state
SlurmdSpoolDir=$TMP/spool
SlurmctldPidFile=$TMP/slurmctld.pid
SlurmdPidFile=$TMP/slurmd.pid
SlurmctldLogFile=$TMP/log/slurmctld.log
SlurmdLogFile=$TMP/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MailProg=/bin/true
ReturnToService=2
SchedulerParameters=batch_sched_delay=0
DependencyParameters=kill_invalid_depend
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -f "$SLURM_CONF" >"$TMP/log/slurmctld.stderr" 2>&1 &
CTLD_PID=$!
for _ in $(seq 100); do scontrol ping >/dev/null 2>&1 && break; sleep 0.1; done
slurmd -D -N "$HOST" -f "$SLURM_CONF" >"$TMP/log/slurmd.stderr" 2>&1 &
SLURMD_PID=$!
for _ in $(seq 150); do [ "$(sinfo -h -n "$HOST" -o %T 2>/dev/null)" = idle ] && break; sleep 0.2; done
[ "$(sinfo -h -n "$HOST" -o %T)" = idle ] || { sinfo; echo "slurm-test: the node is not idle" >&2; exit 1; }
echo "slurm-test: one-node cluster up ($(nproc) CPUs, ports $CTLD_PORT/$SLURMD_PORT) in $(elapsed "$T")"

# The sweep: 2 gains x 20 seeds = 40 runs in 4 shards (10 each, round-robin).
SWEEP=(--set controller.gain=2,4 --seeds 0..20)
cd "$TMP/jobs" # a job's cwd is where sbatch ran
"$BIKELOOP" sweep "${SWEEP[@]}" --emit slurm --shards 4 --out "$TMP/jobs/study" >submit.sh
T=$(date +%s.%N)
bash submit.sh | tee submitted.txt
MERGE_JOB=$(sed -n 's/^merge job \([0-9][0-9]*\):.*/\1/p' submitted.txt)
[ -n "$MERGE_JOB" ] || { echo "slurm-test: the submission printed no merge job" >&2; exit 1; }
STATE=TIMEOUT_WAITING
for _ in $(seq 3000); do # at most about 10 minutes
    S=$(scontrol show job "$MERGE_JOB" -o 2>/dev/null | grep -oE 'JobState=[A-Z_]+' | cut -d= -f2 || true)
    case $S in
        PENDING | CONFIGURING | RUNNING | COMPLETING) sleep 0.2 ;;
        *) STATE=$S; break ;;
    esac
done
echo "slurm-test: merge job $MERGE_JOB $STATE, submit -> merged in $(elapsed "$T")"
[ "$STATE" = COMPLETED ] || exit 1
ls study

# The same sweep on this machine, unsharded: the merged CSV must be its bytes.
T=$(date +%s.%N)
"$BIKELOOP" sweep "${SWEEP[@]}" --jobs "$(nproc)" --out "$TMP/jobs/local" >/dev/null 2>&1
echo "slurm-test: the same 40 runs unsharded here in $(elapsed "$T")"
cmp study/sweep.csv local/sweep.csv
cmp study/sweep.svg local/sweep.svg
[ "$(wc -l <study/sweep.csv)" = 41 ] || { echo "slurm-test: expected a header and 40 rows" >&2; exit 1; }
grep -q '"mode": "merged"' study/sweep.json
grep -q '"shards_merged": 4' study/sweep.json
echo "slurm-test: merged sweep.csv (40 rows) = the unsharded sweep.csv, byte for byte; the plots too"
