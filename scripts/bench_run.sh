#!/usr/bin/env bash
# The default scenario run as two processes over iceoryx2 vs in one process, and with vs
# without the recorder (--log), same machine, same script: wall time of each (median of
# REPEATS, interleaved) and the ratios. Also the bare transport's round trip per tick and
# the recorder's write throughput.
#   scripts/bench_run.sh [SCENARIO.toml] [REPEATS]
set -euo pipefail
cd "$(dirname "$0")/.."
scenario=${1:-config/scenarios/motion_sync.toml}
repeats=${2:-5}
cargo build --release -q
bin=target/release/spacehil
wall() { # prints the command's whole wall time [s], process start-up included
  local t0 t1
  t0=$(date +%s.%N)
  "$bin" run "$scenario" "$@" >/dev/null 2>&1
  t1=$(date +%s.%N)
  awk -v a="$t0" -v b="$t1" 'BEGIN {printf "%.4f\n", b - a}'
}
median() { sort -g | awk '{a[NR] = $1} END {print a[int((NR + 1) / 2)]}'; }
log=$(mktemp -d)/bench.mcap
: >"$log.two" >"$log.one" >"$log.rec"
for _ in $(seq "$repeats"); do
  wall >>"$log.two"
  wall --in-process >>"$log.one"
  wall --log "$log" >>"$log.rec"
done
two=$(median <"$log.two")
one=$(median <"$log.one")
rec=$(median <"$log.rec")
echo "$scenario, median of $repeats runs, wall seconds:"
echo "  two processes (plant + gnc over iceoryx2)  $two"
echo "  in-process                                 $one"
echo "  two processes + recorder (--log)           $rec"
awk -v a="$two" -v b="$one" 'BEGIN {printf "  ratio two-process / in-process             %.3f\n", a / b}'
awk -v a="$rec" -v b="$two" 'BEGIN {printf "  ratio with / without --log                 %.3f\n", a / b}'
echo "  cores: $(nproc)"
rm -rf "$(dirname "$log")"
"$bin" bench bridge "$scenario"
"$bin" bench recorder "$scenario"
