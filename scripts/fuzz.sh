#!/usr/bin/env bash
# Long fuzz run: N mutated inputs (default 2000) of each format (scenario TOML, URDF,
# MCAP, state JSON), drawn from seed S (default 0), through the command line: no panic,
# abort or hang, every refusal with its file (and line). The test suite runs 40 of each.
set -euo pipefail
cd "$(dirname "$0")/.."
N="${1:-2000}"
SEED="${2:-0}"
SPACEHIL_FUZZ_CASES="$N" SPACEHIL_FUZZ_SEED="$SEED" cargo test --release --test fuzz -- --nocapture 2>&1 \
    | grep -E "mutated inputs|test result|panicked|case"
