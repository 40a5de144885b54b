#!/usr/bin/env bash
# A single-node Slurm cluster of its own, for testing the README's job array: munge with a
# key of its own, slurmctld and slurmd (proctrack/linuxproc, task/none) on free ports, all in
# a temporary folder; submits scripts/slurm/montecarlo.sbatch (the README's recipe) for a
# small campaign, waits, merges the shards and checks the merged summary.json is
# byte-identical to the same campaign run unsharded. Stops its daemons by pid.
#
#   scripts/slurm_local.sh [--runs 8] [--shards 4] [--duration 10] [--keep]
#
# Installs slurm-wlm and munge from Debian when missing (as root, or with sudo).
# SPACEHIL_BIN picks the binary (default target/release/spacehil, built when missing).
set -euo pipefail
cd "$(dirname "$0")/.."
runs=8 shards=4 duration=10 keep=0
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) runs=$2; shift 2 ;;
    --shards) shards=$2; shift 2 ;;
    --duration) duration=$2; shift 2 ;;
    --keep) keep=1; shift ;;
    -h|--help) sed -n '2,11p' "$0"; exit 0 ;;
    *) echo "slurm_local.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done

bin=${SPACEHIL_BIN:-target/release/spacehil}
if [ ! -x "$bin" ]; then
  echo "== building $bin"
  cargo build --release -q
fi
bin=$(realpath "$bin")
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
  echo "== installing slurm-wlm and munge (Debian)"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get install -y -q slurm-wlm munge >/dev/null 2>&1 ||
    { $SUDO apt-get update -q >/dev/null && $SUDO apt-get install -y -q slurm-wlm munge >/dev/null; }
fi
export PATH=$PATH:/usr/sbin

work=$(mktemp -d /tmp/spacehil-slurm.XXXXXX)
pids=()
stop() {
  for p in "${pids[@]:-}"; do [ -n "$p" ] && kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]:-}"; do
    for _ in $(seq 1 50); do [ -n "$p" ] && kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    [ -n "$p" ] && kill -9 "$p" 2>/dev/null || true
  done
  if [ "$keep" = 1 ]; then echo "kept $work"; else rm -rf "$work"; fi
}
trap stop EXIT
fail() {
  echo "slurm_local.sh: $*" >&2
  for f in "$work"/*.log; do [ -f "$f" ] && { echo "--- $f" >&2; tail -5 "$f" >&2; }; done
  exit 1
}
# Waits up to $1 seconds for the command after it to succeed.
until_ok() {
  local bound=$1; shift
  for _ in $(seq 1 $((bound * 10))); do "$@" >/dev/null 2>&1 && return 0; sleep 0.1; done
  return 1
}
free_port() {
  local p
  for _ in $(seq 1 100); do
    p=$((20000 + RANDOM % 20000))
    if ! (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then echo "$p"; return; fi
  done
  fail "no free port"
}

echo "== munge with a key of its own"
head -c 1024 /dev/urandom >"$work/munge.key"
chmod 400 "$work/munge.key"
munged -F --force --key-file="$work/munge.key" --socket="$work/munge.sock" \
  --pid-file="$work/munged.pid" --log-file="$work/munged.log" --seed-file="$work/munged.seed" \
  >"$work/munged.out" 2>&1 &
pids+=($!)
until_ok 10 test -S "$work/munge.sock" || fail "munged did not start"

echo "== slurmctld and slurmd"
host=$(hostname -s)
mem=$(awk '/MemTotal/ {print int($2 / 1024 * 0.8)}' /proc/meminfo)
mkdir -p "$work/state" "$work/spool"
cat >"$work/slurm.conf" <<CONF
ClusterName=spacehil
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
SlurmUser=$(id -un)
SlurmdUser=$(id -un)
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$work/munge.sock
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SwitchType=switch/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=$mem State=UNKNOWN
PartitionName=spacehil Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$work/slurm.conf
slurmctld -D -i -f "$SLURM_CONF" >"$work/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -N "$host" -f "$SLURM_CONF" >"$work/slurmd.out" 2>&1 &
pids+=($!)
node_idle() { [ "$(sinfo -h -n "$host" -o %T 2>/dev/null)" = idle ]; }
until_ok 30 node_idle || fail "the node did not come up idle: $(sinfo -h -o '%T %E' 2>&1)"
sinfo

echo "== the README's job array: $runs runs, $shards shards, --duration $duration"
t0=$(date +%s%N)
RUNS=$runs DURATION=$duration OUT="$work/mc" SPACEHIL=$bin timeout 300 \
  sbatch --wait --quiet --array=0-$((shards - 1)) --cpus-per-task=1 --chdir="$PWD" \
  --output="$work/shard-%a.out" scripts/slurm/montecarlo.sbatch ||
  fail "the job array failed: $(cat "$work"/shard-*.out 2>/dev/null | tail -5)"
t1=$(date +%s%N)
"$bin" montecarlo merge "$work"/mc/shard-* --out "$work/mc/all" >"$work/merge.log" 2>&1 ||
  fail "merge failed: $(tail -3 "$work/merge.log")"
echo "== the same campaign unsharded"
"$bin" montecarlo config/scenarios/motion_sync.toml --runs "$runs" --seed 11 --jobs 1 \
  --in-process --duration "$duration" --out "$work/one" >"$work/one.log" 2>&1 ||
  fail "the unsharded campaign failed: $(tail -3 "$work/one.log")"
if cmp -s "$work/mc/all/summary.json" "$work/one/summary.json"; then
  ms=$(((t1 - t0) / 1000000))
  printf 'Slurm: %d runs in %d shards took %d.%01d s; the merged summary.json is byte-identical to the unsharded one\n' \
    "$runs" "$shards" $((ms / 1000)) $((ms % 1000 / 100))
else
  diff <(python3 -m json.tool "$work/mc/all/summary.json") <(python3 -m json.tool "$work/one/summary.json") | head -20 >&2
  fail "the merged summary.json differs from the unsharded one"
fi
