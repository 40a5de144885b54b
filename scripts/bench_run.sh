#!/usr/bin/env bash
# The default scenario run as two processes over iceoryx2 vs in one process, same
# machine, same run: wall time of each (median of REPEATS) and the ratio. Also the bare
# transport's round trip per tick.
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
two=$(for _ in $(seq "$repeats"); do wall; done | median)
one=$(for _ in $(seq "$repeats"); do wall --in-process; done | median)
echo "$scenario, median of $repeats runs, wall seconds:"
echo "  two processes (plant + gnc over iceoryx2)  $two"
echo "  in-process                                 $one"
awk -v a="$two" -v b="$one" 'BEGIN {printf "  ratio two-process / in-process             %.3f\n", a / b}'
"$bin" bench bridge "$scenario"
