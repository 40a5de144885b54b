#!/usr/bin/env bash
# Long soak of the runtime: N runs (default 200), each with one fault injected at a random
# time (a participant killed or stopped, the launcher killed or interrupted), seed S
# (default 15). Prints the figures: faults, hangs, wrong blames, stop latency p99.
# The test suite runs a short version (12 runs).
set -euo pipefail
cd "$(dirname "$0")/.."
N="${1:-200}"
SEED="${2:-15}"
SPACEHIL_SOAK_RUNS="$N" SPACEHIL_SOAK_SEED="$SEED" \
    cargo test --release --test faults random_faults -- --nocapture 2>&1 | grep -E "^(run |soak:|test result|thread)"
