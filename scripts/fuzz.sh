#!/usr/bin/env bash
# Long fuzz run: N mutated inputs (default 2000) of each format (scenario TOML, URDF, MCAP,
# state JSON) through the command line; no panic, abort or hang, every refusal with its
# file (and line). The test suite runs 40 of each.
set -euo pipefail
cd "$(dirname "$0")/.."
N="${1:-2000}"
SPACEHIL_FUZZ_CASES="$N" cargo test --release --test fuzz -- --nocapture 2>&1 \
    | grep -E "mutated inputs|test result|panicked|case"
