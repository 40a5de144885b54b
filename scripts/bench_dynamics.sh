#!/usr/bin/env bash
# Side-by-side dynamics benchmark on one robot, in one run: spacehil (Rust) vs Pinocchio
# 4.1 C++ (from the pip wheel in .venv, compiled here against its headers; needs g++ and
# Debian's libeigen3-dev). Both pinned to the same core. Usage:
#   scripts/bench_dynamics.sh [ROBOT.urdf] [REPEATS]
set -euo pipefail
cd "$(dirname "$0")/.."
urdf=${1:-multibody/tests/data/servicer_7dof.urdf}
repeats=${2:-15}
P=.venv/lib/python3.11/site-packages/cmeel.prefix
[ -d "$P/include/pinocchio" ] || { echo "run scripts/test.sh first (creates .venv with pin)"; exit 1; }
[ -d /usr/include/eigen3 ] || { echo "needs Eigen headers: apt-get install libeigen3-dev"; exit 1; }
mkdir -p target/bench
if [ ! -x target/bench/pinocchio_bench ] || [ scripts/bench/pinocchio_bench.cpp -nt target/bench/pinocchio_bench ]; then
  echo "== compiling the Pinocchio benchmark (about 2 minutes)"
  g++ -O3 -DNDEBUG -std=c++17 -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
    -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 \
    -I"$P/include" -I/usr/include/eigen3 scripts/bench/pinocchio_bench.cpp \
    -o target/bench/pinocchio_bench -L"$P/lib" -lpinocchio_default -Wl,-rpath,"$PWD/$P/lib"
fi
cargo build --release -q
.venv/bin/python scripts/bench/pinocchio_model.py "$urdf" > target/bench/model.txt
core=$(( $(nproc) - 1 ))
ours=$(taskset -c "$core" target/release/spacehil bench dynamics "$urdf" --json --repeats "$repeats")
pin=$(taskset -c "$core" target/bench/pinocchio_bench target/bench/model.txt "$repeats")
.venv/bin/python - "$ours" "$pin" <<'PY'
import json, sys
ours, pin = json.loads(sys.argv[1]), json.loads(sys.argv[2])
print(f"{ours['robot']} ({ours['n_dof']} DOF), ns per call, median of {ours['repeats']} repeats, same core:")
print(f"{'':24}{'spacehil':>10}{'Pinocchio':>11}{'ratio':>8}")
for key, name in [("fd_ns", "forward dynamics"), ("id_ns", "inverse dynamics"), ("h_ns", "H (CRBA)"), ("cu_ns", "C u / nonLinearEffects")]:
    print(f"{name:24}{ours[key]:>10.0f}{pin[key]:>11.0f}{ours[key] / pin[key]:>8.2f}")
PY
