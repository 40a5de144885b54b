#!/usr/bin/env bash
# Monte Carlo throughput, same machine, same script: runs per minute of one campaign with
# --jobs 1 vs --jobs 2, process groups vs --in-process, with and without logs.
#   scripts/bench_montecarlo.sh [SCENARIO.toml] [RUNS]
set -euo pipefail
cd "$(dirname "$0")/.."
scenario=${1:-config/scenarios/motion_sync.toml}
runs=${2:-10}
cargo build --release -q
bin=target/release/spacehil
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "$scenario, $runs runs of the full duration, $(nproc) cores; runs per minute:"
printf '  %-16s %-6s %-6s %10s\n' mode jobs logs runs/min
for mode in processes in-process; do
  for jobs in 1 2; do
    for logs in no yes; do
      out="$tmp/$mode-$jobs-$logs"
      args=(montecarlo "$scenario" --runs "$runs" --jobs "$jobs" --seed 11 --out "$out")
      [ "$mode" = in-process ] && args+=(--in-process)
      [ "$logs" = no ] && args+=(--no-logs)
      "$bin" "${args[@]}" >/dev/null 2>&1
      rpm=$(python3 -c "import json; print(round(json.load(open('$out/timing.json'))['runs_per_minute'], 1))")
      printf '  %-16s %-6s %-6s %10s\n' "$mode" "$jobs" "$logs" "$rpm"
    done
  done
done
