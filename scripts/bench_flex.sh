#!/usr/bin/env bash
# Plant step cost, rigid against flexible forearm, side by side on the same core:
# motion_sync.toml (RK4, 7 joints) and motion_sync_flexible.toml (generalized-alpha,
# 7 joints + 24 elastic coordinates), both at dt = 1 ms. Run ratio on one line.
#   scripts/bench_flex.sh [REPEATS]
set -euo pipefail
cd "$(dirname "$0")/.."
repeats=${1:-15}
cargo build --release -q
core=$(( $(nproc) - 1 ))
rigid=$(taskset -c "$core" target/release/spacehil bench plant config/scenarios/motion_sync.toml --json --repeats "$repeats")
flex=$(taskset -c "$core" target/release/spacehil bench plant config/scenarios/motion_sync_flexible.toml --json --repeats "$repeats")
rigid_again=$(taskset -c "$core" target/release/spacehil bench plant config/scenarios/motion_sync.toml --json --repeats "$repeats")
python3 - "$rigid" "$flex" "$rigid_again" <<'PY'
import json, sys
r, f, r2 = (json.loads(a) for a in sys.argv[1:])
rigid = min(r["step_ns"], r2["step_ns"])
print(f"plant step at dt = {r['dt_ns']} ns, median of {r['repeats']} x 2000 steps, same core:")
print(f"  rigid     {r['n_dof']:>3} DOF, {r['integrator']:<17} {rigid:>9.0f} ns  (runs: {r['step_ns']:.0f}, {r2['step_ns']:.0f})")
print(f"  flexible  {f['n_dof']:>3} DOF, {f['integrator']:<17} {f['step_ns']:>9.0f} ns  "
      f"({f['elastic_coordinates']} elastic, {f['newton_iterations_per_step']:.2f} Newton iterations per step)")
print(f"  ratio flexible / rigid            {f['step_ns'] / rigid:>9.2f}")
cl_r = min(r["closed_loop_step_ns"], r2["closed_loop_step_ns"])
print(f"in closed loop with the flight software (first 20 s of the run, mean):")
print(f"  rigid {cl_r:>9.0f} ns; flexible {f['closed_loop_step_ns']:>9.0f} ns "
      f"({f['closed_loop_newton_iterations_per_step']:.2f} Newton iterations per step); "
      f"ratio {f['closed_loop_step_ns'] / cl_r:.2f}")
print(f"  control period (10 steps + sensors + truth): rigid {r['control_period_wall_ns'] / 1e3:.0f} us, "
      f"flexible {f['control_period_wall_ns'] / 1e3:.0f} us")
PY
