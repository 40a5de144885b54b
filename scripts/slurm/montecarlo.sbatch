#!/bin/bash
# A Monte Carlo campaign as a Slurm job array, one shard per array task; afterwards, once:
#   spacehil montecarlo merge mc/shard-* --out mc/all
# Submit from the repository (or set SCENARIO): sbatch scripts/slurm/montecarlo.sbatch
# Options on the sbatch line override the ones below (--array=0-3 for 4 shards); the
# campaign comes from the environment: RUNS, SEED, SCENARIO, OUT, DURATION, SPACEHIL.
#SBATCH --job-name=spacehil-mc --array=0-7 --cpus-per-task=4
set -euo pipefail
duration=()
[ -n "${DURATION:-}" ] && duration=(--duration "$DURATION")
"${SPACEHIL:-spacehil}" montecarlo "${SCENARIO:-config/scenarios/motion_sync.toml}" \
    --runs "${RUNS:-2000}" --seed "${SEED:-11}" --jobs "$SLURM_CPUS_PER_TASK" --in-process \
    --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" \
    --out "${OUT:-mc}/shard-$SLURM_ARRAY_TASK_ID" "${duration[@]}"
