#!/usr/bin/env bash
# The flight software on another host, measured: the default scenario with the bench and the
# flight host in two network namespaces joined by a veth pair (the Zenoh gateway between
# them, each side with an iceoryx2 root of its own) against the same run over shared memory
# on one host, interleaved, median of REPEATS; the gateway's round trip per tick (p50/p99)
# next to the bare shared-memory round trip; and a realtime run over the link (its deadline
# misses). Needs root and iproute2.
#   scripts/bench_remote.sh [SCENARIO.toml] [REPEATS]
set -euo pipefail
cd "$(dirname "$0")/.."
scenario=$(realpath "${1:-config/scenarios/motion_sync.toml}")
repeats=${2:-3}
cargo build --release -q -p spacehil -p spacehil-gateway
bin=$PWD/target/release/spacehil
[ "$(id -u)" -eq 0 ] || { echo "bench_remote.sh: needs root (ip netns)" >&2; exit 1; }
tag=$$
work=$(mktemp -d)
nb=shbb$tag nf=shbf$tag
cleanup() { ip netns del "$nb" 2>/dev/null || true; ip netns del "$nf" 2>/dev/null || true; rm -rf "$work"; }
trap cleanup EXIT
ip netns add "$nb"
ip netns add "$nf"
ip link add "$nb" netns "$nb" type veth peer name "$nf" netns "$nf"
ip -n "$nb" addr add 10.78.0.1/24 dev "$nb"
ip -n "$nf" addr add 10.78.0.2/24 dev "$nf"
for ns in "$nb" "$nf"; do ip -n "$ns" link set lo up; done
ip -n "$nb" link set "$nb" up
ip -n "$nf" link set "$nf" up
for side in b f; do
  mkdir -p "$work/$side/config"
  printf '[global]\nroot-path = "%s/iox/"\nprefix = "%s%s_"\n' "$work/$side" "$side" "$tag" \
    >"$work/$side/config/iceoryx2.toml"
done
export SPACEHIL_RUN_SECRET
SPACEHIL_RUN_SECRET=$(od -An -N16 -tx1 /dev/urandom | tr -d ' \n')
now() { date +%s.%N; }
port=7600
remote() { # one remote run; prints "wall_s p50_us p99_us deadline_misses"
  port=$((port + 1))
  local id=bench$tag-$port t0 t1 out
  t0=$(now)
  (cd "$work/f" && ip netns exec "$nf" "$bin" gnc --scenario "$scenario" --run-id "$id" \
    --connect "tcp/10.78.0.1:$port" >/dev/null 2>&1) &
  out=$(cd "$work/b" && ip netns exec "$nb" "$bin" run "$scenario" --run-id "$id" \
    --remote-gnc "tcp/10.78.0.1:$port" "$@" 2>/dev/null)
  t1=$(now)
  wait
  echo "$out" | awk -v a="$t0" -v b="$t1" '
    /round trip p50/ {for (i = 1; i <= NF; i++) {if ($i == "p50") p50 = $(i + 1); if ($i == "p99") p99 = $(i + 1)}}
    /deadline misses/ {for (i = 1; i <= NF; i++) if ($i == "deadline") m = $(i - 1)}
    END {printf "%.3f %s %s %s\n", b - a, p50, p99, m}'
}
local_run() {
  local t0 t1
  t0=$(now)
  "$bin" run "$scenario" >/dev/null 2>&1
  t1=$(now)
  awk -v a="$t0" -v b="$t1" 'BEGIN {printf "%.3f\n", b - a}'
}
median() { sort -g | awk '{a[NR] = $1} END {print a[int((NR + 1) / 2)]}'; }
: >"$work/local" >"$work/remote"
for _ in $(seq "$repeats"); do
  local_run >>"$work/local"
  remote >>"$work/remote"
done
shm=$("$bin" bench bridge "$scenario" --json 2>/dev/null)
rt=$(remote --realtime --duration 10)
l=$(median <"$work/local")
r=$(cut -d' ' -f1 "$work/remote" | median)
p50=$(cut -d' ' -f2 "$work/remote" | median)
p99=$(cut -d' ' -f3 "$work/remote" | median)
echo "scenario $scenario, $repeats runs each (median), $(nproc) cores"
echo "  wall time, flight software on this host (shared memory):  $l s"
echo "  wall time, flight software on the other host (Zenoh):     $r s   ratio $(awk -v a="$r" -v b="$l" 'BEGIN {printf "%.2f", a / b}')"
echo "  round trip per tick over the link (gateway, incl. the flight software): p50 $p50 us, p99 $p99 us"
shm_text=$(echo "$shm" | python3 -c 'import json, sys; j = json.load(sys.stdin); print("p50 %.1f us, p99 %.1f us" % (j["ipc_median_ns"] / 1e3, j["ipc_p99_ns"] / 1e3))')
echo "  round trip per tick over shared memory (spacehil bench bridge, PD-hold peer): $shm_text"
echo "  realtime over the link, 10 s: $(echo "$rt" | awk '{print $4 " deadline misses, round trip p50 " $2 " us, p99 " $3 " us"}')"
