#!/usr/bin/env bash
# Builds the Python package into a virtual environment and runs its test suite.
#
#   scripts/test-python.sh            # venv in .venv, wheel built in release mode
#
# Environment: REDPLAN_VENV (venv directory, default .venv), PYTHON (interpreter that makes the
# venv, default python3), CARGO_TARGET_DIR (default target/, shared with cargo so the core is
# compiled once), REDPLAN_BIN (the CLI the parity tests compare against; built when unset).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${REDPLAN_VENV:-$root/.venv}"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$root/target}"
started=$SECONDS

step() { printf '== %s (%ds)\n' "$1" $((SECONDS - started)); }

if [ ! -x "$venv/bin/python" ]; then
    step "creating $venv"
    "${PYTHON:-python3}" -m venv "$venv"
fi
py="$venv/bin/python"

step "installing the build and test tools"
"$py" -m pip install --quiet --disable-pip-version-check --upgrade pip
"$py" -m pip install --quiet --disable-pip-version-check \
    "maturin>=1.16,<2" "numpy>=1.21" "matplotlib>=3.5" "pytest>=7" "mypy>=1.10" "ruff==0.17.7" \
    "dask[distributed]>=2024.1" "pandas>=1.5" "pin>=4,<5" "example-robot-data>=4"

if [ -z "${REDPLAN_BIN:-}" ]; then
    step "building the redplan CLI for the parity tests"
    cargo build --release --quiet --bin redplan --manifest-path "$root/Cargo.toml"
    export REDPLAN_BIN="$CARGO_TARGET_DIR/release/redplan"
fi

step "building and installing the wheel"
# The tools are in the venv already, so build in it (no isolated download of maturin); reinstall
# even when the version number has not changed.
"$py" -m pip install --quiet --disable-pip-version-check --no-build-isolation \
    --force-reinstall --no-deps "$root/crates/redplan-py"

step "ruff (lint of the Python package, its tests and the examples)"
"$venv/bin/ruff" check "$root/crates/redplan-py/python" "$root/crates/redplan-py/tests" "$root/examples"

step "running pytest"
cd "$root/crates/redplan-py"
"$py" -m pytest -q tests "$@"
step "done"
