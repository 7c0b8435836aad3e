#!/usr/bin/env bash
# The first seconds: asad's paper rule against the numba peer, in one run
# (benches/numba_peer.py), with numba from pip in a venv this script makes.
#   benches/first_seconds.sh [--steps 60000] [--runs 5]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked -q
# Where cargo put it: a CARGO_TARGET_DIR moves the binary.
ASAD=${CARGO_TARGET_DIR:-target}/release/asad
VENV=${VENV:-target/numba-venv}
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install -q --disable-pip-version-check numba numpy
fi
"$VENV/bin/python" benches/numba_peer.py "$ASAD" "$@"
