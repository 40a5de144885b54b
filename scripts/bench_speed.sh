#!/usr/bin/env bash
# Speed of the adaptive integrator (the default, Dormand-Prince 5(4)) against the fixed 1 ms
# RK4 step, same machine, same script: the scenario in-process on one core (real-time
# factor, median of REPEATS, interleaved), and its Monte Carlo campaign's runs per minute
# (in-process, no logs) with --jobs 1 on one core and --jobs 2; the ratios.
#   scripts/bench_speed.sh [SCENARIO.toml] [REPEATS] [RUNS]
set -euo pipefail
cd "$(dirname "$0")/.."
scenario=${1:-config/scenarios/motion_sync.toml}
repeats=${2:-7}
runs=${3:-20}
cargo build --release -q
bin=$PWD/target/release/spacehil
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# The scenario twice, next to its robot files: as it is, and with the fixed step.
dir=$(cd "$(dirname "$scenario")" && pwd)
adaptive=$dir/.bench-adaptive-$$.toml
fixed=$dir/.bench-fixed-$$.toml
trap 'rm -rf "$tmp" "$adaptive" "$fixed"' EXIT
cp "$scenario" "$adaptive"
sed 's/^\[run\]$/[run]\nintegrator = "rk4"/' "$scenario" >"$fixed"
grep -q '^integrator = "rk4"' "$fixed" || { echo "bench_speed.sh: no [run] table in $scenario" >&2; exit 1; }
one_core=()
command -v taskset >/dev/null && one_core=(taskset -c "$(($(nproc) - 1))")
factor() { # real-time factor of one in-process run
  "${one_core[@]}" "$bin" run "$1" --in-process --summary-json "$tmp/s.json" --force >/dev/null 2>&1
  python3 -c "import json; s = json.load(open('$tmp/s.json')); print(s['sim_s'] / s['wall_s'])"
}
median() { sort -g | awk '{a[NR] = $1} END {print a[int((NR + 1) / 2)]}'; }
: >"$tmp/a" >"$tmp/f"
for _ in $(seq "$repeats"); do
  factor "$adaptive" >>"$tmp/a"
  factor "$fixed" >>"$tmp/f"
done
a=$(median <"$tmp/a")
f=$(median <"$tmp/f")
echo "$scenario in-process on one core, median of $repeats runs (real-time factor):"
awk -v a="$a" -v f="$f" 'BEGIN {
  printf "  fixed 1 ms RK4                 %8.1fx\n", f
  printf "  adaptive (default)             %8.1fx\n", a
  printf "  ratio adaptive / fixed         %8.2f\n", a / f }'
rpm() { # runs per minute of the campaign of $1 with --jobs $2
  local out=$tmp/mc-$RANDOM
  local pin=()
  [ "$2" = 1 ] && pin=("${one_core[@]}")
  "${pin[@]}" "$bin" montecarlo "$1" --runs "$runs" --jobs "$2" --seed 11 --in-process --no-logs --out "$out" >/dev/null 2>&1
  python3 -c "import json; print(json.load(open('$out/timing.json'))['runs_per_minute'])"
}
echo "its campaign, $runs runs, in-process, no logs (runs per minute):"
for jobs in 1 2; do
  ca=$(rpm "$adaptive" "$jobs")
  cf=$(rpm "$fixed" "$jobs")
  awk -v a="$ca" -v f="$cf" -v j="$jobs" 'BEGIN {
    printf "  --jobs %d  fixed %7.1f  adaptive %7.1f  ratio %5.2f\n", j, f, a, a / f }'
done
echo "  cores: $(nproc)"
