#!/usr/bin/env bash
# Checks what the tests need before anything is built, and says what to install for each
# thing missing (all of them at once). scripts/test.sh runs it first.
#
#   scripts/prereqs.sh
set -uo pipefail
cd "$(dirname "$0")/.."
missing=0
need() { echo "prerequisite missing: $1" >&2; echo "  -> $2" >&2; missing=1; }

# Rust at the version Cargo.toml asks for.
want_rust=$(sed -n 's/^rust-version = "\(.*\)"/\1/p' Cargo.toml)
if ! command -v cargo >/dev/null; then
  need "Rust (cargo) >= $want_rust" "install it with rustup: https://rustup.rs"
else
  have=$(rustc --version | awk '{print $2}')
  if [ "$(printf '%s\n%s\n' "$want_rust" "$have" | sort -V | head -1)" != "$want_rust" ]; then
    need "Rust >= $want_rust (this is $have)" "rustup update stable"
  fi
fi

# Python >= 3.11 with venv (the oracles' numpy and pinocchio wheels need 3.11).
if ! command -v python3 >/dev/null; then
  need "Python >= 3.11" "apt install python3 python3-venv (or your system's equivalent)"
elif ! python3 -c 'import sys; sys.exit(sys.version_info < (3, 11))'; then
  need "Python >= 3.11 (this is $(python3 -V 2>&1))" "install Python 3.11 or newer; pip stops at numpy on older ones"
elif [ ! -x .venv/bin/python ] && ! python3 -c 'import venv, ensurepip' 2>/dev/null; then
  need "Python's venv module with ensurepip" "apt install python3-venv"
fi

# A TrueType font for the plots' labels (the places plot/src/lib.rs looks, or SPACEHIL_FONT).
font=""
for f in "${SPACEHIL_FONT:-}" /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf \
  /usr/share/fonts/TTF/DejaVuSans.ttf /usr/share/fonts/dejavu/DejaVuSans.ttf \
  /usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf \
  /usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf; do
  [ -n "$f" ] && [ -f "$f" ] && font=$f && break
done
[ -n "$font" ] || need "a TrueType font for the plots" "apt install fonts-dejavu-core, or set SPACEHIL_FONT=/path/to/font.ttf"

# A C and C++ compiler, pkg-config and CMake: the SDK tests build the C/C++ examples.
for tool in cc c++ pkg-config cmake; do
  command -v "$tool" >/dev/null || need "$tool (the SDK tests build the C and C++ examples)" "apt install build-essential pkg-config cmake"
done

if [ $missing = 1 ]; then
  echo "Install the above and run scripts/test.sh again." >&2
  exit 1
fi
echo "== prerequisites: Rust $(rustc --version | awk '{print $2}'), $(python3 -V), font $font, cc, c++, pkg-config, cmake"
