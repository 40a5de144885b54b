#!/usr/bin/env bash
# Runs every test: the Rust unit and integration tests, then the Python tests (Pinocchio
# oracles, logs, the live view) against the built `spacehil` binary and the Python API.
# Checks the prerequisites first and creates .venv on first use.
#
# Everything builds in the release profile, the one `cargo run --release` (README) uses:
# one compile serves the tests and the runs.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/prereqs.sh
if ! .venv/bin/python -c "import pinocchio, pytest, numpy, iceoryx2, mcap, mcap_ros2, zstandard, foxglove_schemas_protobuf, setuptools, websockets, maturin, pandas, matplotlib, junitparser" 2>/dev/null || [ ! -x .venv/bin/fpp-check ] || [ ! -x .venv/bin/fpp-syntax ]; then
  echo "== creating .venv with the test oracles (scripts/requirements.txt: about 530 MB from PyPI, once)"
  python3 -m venv .venv
  if ! .venv/bin/pip install --disable-pip-version-check -q -r scripts/requirements.txt; then
    echo "test.sh: pip could not install scripts/requirements.txt. The oracles come from PyPI" >&2
    echo "  (or the index in PIP_INDEX_URL): check the network or proxy, then run scripts/test.sh again." >&2
    exit 1
  fi
fi
echo "== cargo test (release profile)"
# Builds everything the tests use with the same features, the examples and the SDK's
# shared and static libraries included (tests/sdk.rs installs and links against them).
cargo build --release --workspace --all-targets
cargo test --release --workspace --all-targets
echo "== the Python API (python/: PyO3 + maturin, into .venv; shares target/ with cargo)"
PATH="$PWD/.venv/bin:$PATH" CARGO_TARGET_DIR="$PWD/target" .venv/bin/pip install --disable-pip-version-check -q --no-build-isolation --no-deps --force-reinstall ./python
echo "== python oracle tests"
SPACEHIL_BIN="$PWD/target/release/spacehil" .venv/bin/python -m pytest -q -rs tests/python
