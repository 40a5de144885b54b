#!/usr/bin/env bash
# Plant step cost with contact, side by side in one run on one core: the capture scenario
# (closing in early) without a contact model, with it while apart, and touching (with its
# RK4 sub-steps, and per sub-step).
#   scripts/bench_contact.sh [SCENARIO]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q
core=$(( $(nproc) - 1 ))
taskset -c "$core" target/release/spacehil bench contact "${1:-config/scenarios/capture_contact.toml}"
