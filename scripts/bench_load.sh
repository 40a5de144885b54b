#!/usr/bin/env bash
# Lockstep on a busy machine: the shipped default scenario as separate processes and
# in-process, with N CPU hogs (N = 0, the core count, twice the core count), interleaved
# repeats, medians and the ratio; then a Monte Carlo campaign with --jobs above the core
# count under hogs, checked against the same campaign run idle with --jobs 1.
#
#   scripts/bench_load.sh [--repeats 3] [--duration S] [--runs 100] [--mc-duration 20] [--no-mc]
#                         [--hogs-in-this-session]
#
# The hogs run in a session of their own (setsid), as another user's job or a build in
# another terminal does: Linux's autogroup scheduling then shares the cores between their
# session and this one. --hogs-in-this-session starts them in this script's session
# instead, where every process competes one by one (the harder case for two processes).
#
# SPACEHIL_BIN picks the binary (default target/release/spacehil, built when missing).
set -euo pipefail
cd "$(dirname "$0")/.."

repeats=3 duration="" runs=100 mc_duration=20 mc=1 own_session=1
while [ $# -gt 0 ]; do
  case "$1" in
    --repeats) repeats=$2; shift 2 ;;
    --duration) duration=$2; shift 2 ;;
    --runs) runs=$2; shift 2 ;;
    --mc-duration) mc_duration=$2; shift 2 ;;
    --no-mc) mc=0; shift ;;
    --hogs-in-this-session) own_session=0; shift ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) echo "bench_load.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done

bin=${SPACEHIL_BIN:-target/release/spacehil}
if [ ! -x "$bin" ]; then
  echo "== building $bin"
  cargo build --release -q
fi
scenario=config/scenarios/motion_sync.toml
cores=$(nproc)
work=$(mktemp -d)
hogs=()
stop_hogs() {
  for p in "${hogs[@]:-}"; do [ -n "$p" ] && kill "$p" 2>/dev/null || true; done
  hogs=()
}
trap 'stop_hogs; rm -rf "$work"' EXIT
start_hogs() {
  for _ in $(seq 1 "$1"); do
    if [ "$own_session" = 1 ]; then
      setsid bash -c 'while :; do :; done' &
    else
      (while :; do :; done) &
    fi
    hogs+=($!)
  done
}
dur_args=()
[ -n "$duration" ] && dur_args=(--duration "$duration")

# One run: its wall seconds and its stream digest.
one() {
  local out=$work/s.json t0 t1
  t0=$(date +%s.%N)
  rm -f "$out"
  "$bin" run "$scenario" "${dur_args[@]}" "$@" --summary-json "$out" >/dev/null 2>"$work/err" || {
    echo "FAILED: $bin run $* ($(tail -1 "$work/err"))" >&2; echo "nan failed"; return; }
  t1=$(date +%s.%N)
  echo "$(echo "$t1 - $t0" | bc -l) $(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["stream_digest"])' "$out")"
}
median() { sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }

printf '%-8s %14s %14s %8s  %s\n' "hogs" "two-process s" "in-process s" "ratio" "digests"
for n in 0 "$cores" $((2 * cores)); do
  start_hogs "$n"
  sleep 0.5
  : >"$work/two"; : >"$work/one"; digests=""
  for _ in $(seq 1 "$repeats"); do
    read -r t d < <(one); echo "$t" >>"$work/two"; digests+="$d "
    read -r t d < <(one --in-process); echo "$t" >>"$work/one"; digests+="$d "
  done
  stop_hogs
  two=$(median <"$work/two"); inp=$(median <"$work/one")
  if [ "$two" = nan ] || [ "$inp" = nan ]; then
    printf '%-8s %14s %14s %8s  %s\n' "$n" "$two" "$inp" "-" "runs FAILED (see above)"
    continue
  fi
  same=$(echo "$digests" | tr ' ' '\n' | sort -u | grep -c . || true)
  printf '%-8s %14.2f %14.2f %8.2f  %s\n' "$n" "$two" "$inp" "$(echo "$two / $inp" | bc -l)" \
    "$([ "$same" = 1 ] && echo "all equal" || echo "DIFFER: $digests")"
done

[ "$mc" = 1 ] || exit 0
jobs=$((2 * cores))
echo
echo "== Monte Carlo: $runs runs of $mc_duration s, --jobs $jobs with $cores hogs, vs --jobs 1 idle"
"$bin" montecarlo "$scenario" --runs "$runs" --jobs 1 --seed 11 --duration "$mc_duration" \
  --out "$work/idle" >/dev/null 2>&1 || echo "the idle campaign failed (see its report)"
start_hogs "$cores"
t0=$(date +%s.%N)
"$bin" montecarlo "$scenario" --runs "$runs" --jobs "$jobs" --seed 11 --duration "$mc_duration" \
  --out "$work/busy" >/dev/null 2>&1 || echo "the busy campaign failed (see its report)"
t1=$(date +%s.%N)
stop_hogs
python3 - "$work/idle/summary.json" "$work/busy" "$(echo "$t1 - $t0" | bc -l)" <<'PY'
import glob, json, sys
idle, busy, wall = sys.argv[1], sys.argv[2], float(sys.argv[3])
records = [json.load(open(p)) for p in sorted(glob.glob(busy + "/runs/*.result.json"))]
failed = [r for r in records if r.get("status") != "completed"]
retried = [r for r in records if r.get("attempts", 1) > 1]
same = open(idle, "rb").read() == open(busy + "/summary.json", "rb").read()
print(f"  {len(records)} runs in {wall:.1f} s: {len(failed)} failed, {len(retried)} retried "
      f"(infrastructure), summary.json {'byte-identical to' if same else 'DIFFERS from'} the idle --jobs 1 one")
for r in failed[:5]:
    print(f"  run {r['index']}: {r.get('reason')}")
PY
