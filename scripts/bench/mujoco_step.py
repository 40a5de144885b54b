"""MuJoCo's mj_step on the same arm, for scripts/bench_plant.sh: the URDF with a free
joint on the base, RK4 at the scenario's step, no gravity, no contacts. Stepping runs in C
through mujoco.rollout (no Python in the loop). Prints ns per step as JSON."""

import json
import sys
import time

import mujoco
import numpy as np
from mujoco import rollout

urdf, dt, repeats = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
spec = mujoco.MjSpec.from_file(urdf)
spec.compiler.fusestatic = False
base = spec.worldbody.first_body()
base.add_freejoint()
spec.option.timestep = dt
spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
spec.option.gravity = [0, 0, 0]
spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
model = spec.compile()
data = mujoco.MjData(model)
rng = np.random.default_rng(1)
data.qvel[:] = rng.uniform(-0.1, 0.1, model.nv)
state = np.zeros(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
nstep = 2000
control = np.zeros((1, nstep, model.nu))
times = []
for _ in range(repeats):
    t0 = time.perf_counter_ns()
    rollout.rollout(model, data, state[None, :], control, nstep=nstep)
    times.append((time.perf_counter_ns() - t0) / nstep)
times.sort()
print(json.dumps({"nv": model.nv, "step_ns": times[len(times) // 2]}))
