#!/usr/bin/env bash
# Runs every test: the Rust unit and integration tests, then the Python oracle tests
# (Pinocchio) against the built `spacehil` binary. Creates .venv on first use.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! .venv/bin/python -c "import pinocchio, pytest, numpy, iceoryx2, mcap, mcap_ros2, zstandard, foxglove_schemas_protobuf, setuptools" 2>/dev/null; then
  echo "== creating .venv with the test oracles (scripts/requirements.txt)"
  python3 -m venv .venv
  .venv/bin/pip install --disable-pip-version-check -q -r scripts/requirements.txt
fi
echo "== cargo test"
# Builds everything the tests build, and with the same features, plus the SDK's shared
# and static libraries in target/debug, which tests/sdk.rs installs and links against.
cargo build --workspace --all-targets
cargo test --workspace --all-targets
echo "== python oracle tests"
SPACEHIL_BIN="$PWD/target/debug/spacehil" .venv/bin/python -m pytest -q tests/python
