#!/usr/bin/env bash
# Sets up and runs every test of the project: the Rust crates (unit, integration and
# end-to-end tests, in release mode because the planners' tests run real searches) and the
# Python package (built into a fresh virtual environment).
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== Rust: formatting and lints =="
cargo fmt --all --check
cargo clippy --release --all-targets --quiet -- -D warnings

echo "== Rust: cargo test (release) =="
cargo test --release --all-targets --no-fail-fast

if [ -f scripts/test-python.sh ]; then
  echo "== Python: wheel + pytest =="
  bash scripts/test-python.sh
fi
