#!/usr/bin/env bash
# The seam speed with and without run-in and run-out: plans examples with `--ends seam` and
# `--ends rest` and prints one markdown table row per example and planner: both certified seam
# speeds (m/s), the run-in and run-out lengths (m), the seam's and the whole motion's time (s).
# "none" is a plan that exits 1.
#
#   scripts/run-ends-table.sh [--bin PATH]
#
# Examples paper, paper-margin, ur5-weld-line and panda-circle; planners paper, global, fixed and
# pinv; `--bound-budget 0`. Needs bash, python3 and a built `redplan` (default
# target/release/redplan).
set -euo pipefail

repo=$(cd "$(dirname "$0")/.." && pwd)
bin="$repo/target/release/redplan"
if [ "${1:-}" = "--bin" ]; then bin=${2:?--bin needs a path}; shift 2; fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# Prints the plan's fields: "SPEED" for the seam alone, "SPEED IN OUT SEAM_TIME TOTAL" from rest.
plan() {
  rm -f "$work/plan.json"
  if "$bin" plan "$@" --bound-budget 0 -q --out "$work/plan.json" >/dev/null 2>&1; then
    python3 - "$work/plan.json" <<'PY'
import json, sys
plan = json.load(open(sys.argv[1]))
run = plan.get("run")
fields = [f"{plan['speed']:.4f}"]
if run:
    t0, t1 = run["seam_interval"]
    fields += [f"{run['run_in_length']:.4f}", f"{run['run_out_length']:.4f}", f"{t1 - t0:.5f}", f"{run['duration']:.5f}"]
print(" ".join(fields))
PY
  else
    echo "none - - - -"
  fi
}

echo "| example | planner | seam speed (seam alone) | seam speed (rest to rest) | run-in (m) | run-out (m) | seam time (s) | total time (s) |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
for example in paper paper-margin ur5-weld-line panda-circle; do
  "$bin" scenario --example "$example" >"$work/scenario.toml"
  for planner in paper global fixed pinv; do
    read -r alone < <(plan "$work/scenario.toml" --planner "$planner" --ends seam)
    read -r rest run_in run_out seam total < <(plan "$work/scenario.toml" --planner "$planner" --ends rest)
    echo "| $example | $planner | $alone | $rest | $run_in | $run_out | $seam | $total |"
  done
done
