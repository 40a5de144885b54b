#!/usr/bin/env bash
# One plant step of a scenario (RK4: servicer + target + orbit) next to MuJoCo's mj_step
# with RK4 on the same arm (free joint, no gravity, no contacts), same core, one run.
#   scripts/bench_plant.sh [SCENARIO.toml] [REPEATS]
set -euo pipefail
cd "$(dirname "$0")/.."
scenario=${1:-config/scenarios/motion_sync.toml}
repeats=${2:-15}
.venv/bin/python -c "import mujoco" 2>/dev/null || .venv/bin/pip install -q --disable-pip-version-check mujoco==4.0.0
cargo build --release -q
core=$(( $(nproc) - 1 ))
ours=$(taskset -c "$core" target/release/spacehil bench plant "$scenario" --json --repeats "$repeats")
robot=$(target/release/spacehil check "$scenario" | awk '/robot/ {print $2}')
dt=$(echo "$ours" | .venv/bin/python -c "import json,sys; print(json.load(sys.stdin)['dt_ns'] * 1e-9)")
mj=$(taskset -c "$core" .venv/bin/python scripts/bench/mujoco_step.py "$robot" "$dt" "$repeats")
.venv/bin/python - "$ours" "$mj" <<'PY'
import json, sys
ours, mj = json.loads(sys.argv[1]), json.loads(sys.argv[2])
print(f"{ours['robot']} ({ours['n_dof']} DOF), RK4 at dt = {ours['dt_ns']} ns, ns per step, same core:")
print(f"  spacehil plant step (with target, orbit, sensors' state) {ours['step_ns']:>8.0f}")
print(f"  MuJoCo mj_step, RK4 (arm only)                          {mj['step_ns']:>8.0f}")
print(f"  ratio spacehil / MuJoCo                                 {ours['step_ns'] / mj['step_ns']:>8.2f}")
PY
