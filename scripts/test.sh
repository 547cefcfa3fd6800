#!/usr/bin/env bash
# Sets up and runs every test of the project: the Rust crates (unit, integration and
# end-to-end tests, in release mode because the planners' tests run real searches) and the
# Python package (built into a fresh virtual environment).
set -euo pipefail
cd "$(dirname "$0")/.."

# The animation test renders pages in a real headless browser (Debian's Chromium).
if ! command -v chromium >/dev/null 2>&1 && [ -z "${REDPLAN_CHROMIUM:-}" ]; then
  echo "== installing Chromium (Debian package) for the animation test =="
  sudo_cmd=""
  if [ "$(id -u)" -ne 0 ]; then sudo_cmd="sudo"; fi
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq chromium >/dev/null
fi

echo "== Rust: formatting and lints =="
cargo fmt --all --check
cargo clippy --release --all-targets --quiet -- -D warnings

echo "== Rust: cargo test (release) =="
cargo test --release --all-targets --no-fail-fast

if [ -f scripts/test-python.sh ]; then
  echo "== Python: wheel + pytest =="
  bash scripts/test-python.sh
fi
