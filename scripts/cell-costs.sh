#!/usr/bin/env bash
# What the cell costs in seam speed: plans each cell example four ways -- the seam alone without
# its obstacles, from rest to rest without them, the seam alone with them, and the example as
# written (from rest to rest, with them) -- and prints one markdown table row per example and
# planner: the certified seam speeds (m/s), the rest-to-rest motion's duration (s) and the proven
# clearance (m). "none" is a plan that exits 1 (no certified motion).
#
#   scripts/cell-costs.sh [--bin PATH] [EXAMPLE ...]
#
# Default examples: paper-cell ur5-weld-cell panda-dispense-cell; planners paper, global and
# fixed; `--bound-budget 0` (the bound is not part of the plan). Needs bash, python3 and a built
# `redplan` (default target/release/redplan).
set -euo pipefail

repo=$(cd "$(dirname "$0")/.." && pwd)
bin="$repo/target/release/redplan"
if [ "${1:-}" = "--bin" ]; then bin=${2:?--bin needs a path}; shift 2; fi
examples=("$@")
[ ${#examples[@]} -gt 0 ] || examples=(paper-cell ur5-weld-cell panda-dispense-cell)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# The example without its [collision] table and obstacles.
without_collision() {
  awk '/^\[/ { skip = ($0 ~ /^\[\[?collision[].]/) } !skip' "$1"
}

# Prints "SPEED DURATION CLEARANCE" of a plan, or "none - -".
plan() {
  local out="$work/plan.json"
  rm -f "$out"
  if "$bin" plan "$@" --bound-budget 0 -q --out "$out" >/dev/null 2>"$work/stderr"; then
    python3 - "$out" <<'PY'
import json, sys
plan = json.load(open(sys.argv[1]))
run = plan.get("run") or {}
clearance = plan["certificate"].get("proven_clearance")
print(f"{plan['speed']:.4f}", f"{run['duration']:.4f}" if run else "-", f"{clearance:.4f}" if clearance is not None else "-")
PY
  else
    echo "none - -"
  fi
}

echo "| example | planner | seam alone, no obstacles | rest to rest, no obstacles | seam alone, obstacles | rest to rest, obstacles (the example) | duration (s) | proven clearance (m) |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
for example in "${examples[@]}"; do
  "$bin" scenario --example "$example" >"$work/cell.toml"
  without_collision "$work/cell.toml" >"$work/open.toml"
  for planner in paper global fixed; do
    read -r bare _ _ < <(plan "$work/open.toml" --planner "$planner" --ends seam)
    read -r rest _ _ < <(plan "$work/open.toml" --planner "$planner" --ends rest)
    read -r walled _ _ < <(plan "$work/cell.toml" --planner "$planner" --ends seam)
    read -r cell duration clearance < <(plan "$work/cell.toml" --planner "$planner" --ends rest)
    echo "| $example | $planner | $bare | $rest | $walled | $cell | $duration | $clearance |"
  done
done
