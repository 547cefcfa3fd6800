#!/usr/bin/env bash
# Plans every embedded example and the first seeded sweep scenarios with two builds of redplan,
# the working tree's and a base commit's, and checks that the plans are the same: the plan JSON
# byte for byte once its wall-clock times are blanked, the samples CSV byte for byte, the exit
# code and stderr exactly. Prints one line per case and exits 1 on any difference.
#
#   scripts/compare-plans.sh BASE_COMMIT        build BASE_COMMIT and compare with it
#   scripts/compare-plans.sh --base-bin PATH    compare with an already built `redplan`
#
# Options:
#   --sweep N     sweep scenarios planned (default 10; 0 for the examples only)
#   --work DIR    where the scenario files, plans and logs go (default target/compare-plans,
#                 emptied first); the differing files stay there for a look
#
# BASE_COMMIT is checked out in a git worktree at target/compare-base/worktree and built with
# CARGO_TARGET_DIR=target/compare-base/target (COMPARE_BASE_DIR moves both), both kept, so a
# repeated run builds only what changed. The sweep scenarios are written once, by the working
# tree (crates/redplan-core/examples/write_sweep.rs), and both builds plan the same files; each
# build plans its own copy of an example (`redplan scenario --example NAME`). Planners `paper`
# and `global`, `--bound-budget 0` where the build has the flag (the bound is timed, not planned).
# Needs bash, git, cargo and python3.
set -euo pipefail

usage() {
  sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//' >&2
  exit 2
}

repo=$(cd "$(dirname "$0")/.." && pwd)
base_commit=""
base_bin=""
sweep=10
work="$repo/target/compare-plans"
while [ $# -gt 0 ]; do
  case "$1" in
    --base-bin) base_bin=${2:?--base-bin needs a path}; shift 2 ;;
    --sweep) sweep=${2:?--sweep needs a count}; shift 2 ;;
    --work) work=${2:?--work needs a directory}; shift 2 ;;
    -h|--help) usage ;;
    -*) echo "unknown option $1" >&2; usage ;;
    *) [ -z "$base_commit" ] || usage; base_commit=$1; shift ;;
  esac
done
if [ -n "$base_bin" ] && [ -n "$base_commit" ]; then
  echo "give BASE_COMMIT or --base-bin, not both" >&2
  exit 2
fi
[ -n "$base_bin" ] || [ -n "$base_commit" ] || usage
case "$sweep" in ''|*[!0-9]*) echo "--sweep: not a count: $sweep" >&2; exit 2 ;; esac

log() { echo "== $*" >&2; }

cd "$repo"
target_dir=$(cargo metadata --format-version 1 --no-deps |
  python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')

if [ -n "$base_commit" ]; then
  commit=$(git rev-parse --verify --quiet "$base_commit^{commit}") ||
    { echo "not a commit: $base_commit" >&2; exit 2; }
  base_dir=${COMPARE_BASE_DIR:-$target_dir/compare-base}
  tree="$base_dir/worktree"
  git worktree prune
  if [ -e "$tree/.git" ] && git -C "$tree" rev-parse --git-dir >/dev/null 2>&1; then
    git -C "$tree" checkout --quiet --force --detach "$commit"
  else
    rm -rf "$tree"
    mkdir -p "$base_dir"
    git worktree add --quiet --detach "$tree" "$commit"
  fi
  log "building the base $(git rev-parse --short "$commit") in $tree"
  (cd "$tree" && CARGO_TARGET_DIR="$base_dir/target" cargo build --release --quiet --bin redplan)
  base_bin="$base_dir/target/release/redplan"
fi
[ -x "$base_bin" ] || { echo "no executable at $base_bin" >&2; exit 2; }

log "building the working tree"
cargo build --release --quiet --bin redplan
new_bin="$target_dir/release/redplan"

if [ -d "$work" ] && [ -n "$(ls -A "$work")" ] && [ ! -e "$work/compare.py" ]; then
  echo "--work $work: not empty and not an earlier comparison's; not emptying it" >&2
  exit 2
fi
rm -rf "$work"
mkdir -p "$work/base" "$work/new" "$work/sweep"
if [ "$sweep" -gt 0 ]; then
  log "writing $sweep sweep scenarios to $work/sweep"
  cargo run --release --quiet --example write_sweep -- "$work/sweep" "$sweep"
fi

# The blanking and comparison, one case at a time: compare.py DIR_BASE DIR_NEW STEM.
cat >"$work/compare.py" <<'EOF'
"""Compares one case's outputs of the two builds; prints `same` or `DIFFERENT: what`."""
import json
import re
import sys

base, new, stem = sys.argv[1:]
# The plan's wall-clock times (PlanStats.wall_time_s, PlanBound.time_s): the only fields that
# differ between two runs of one build.
TIMING = re.compile(rb'("(?:wall_time_s|time_s)"\s*:\s*)-?[0-9][0-9.eE+-]*')


def read(side, ext):
    try:
        with open(f"{side}/{stem}.{ext}", "rb") as f:
            return f.read()
    except FileNotFoundError:
        return None


def first_json_difference(a, b, path="$"):
    if type(a) is not type(b):
        return f"{path}: {json.dumps(a)[:80]} vs {json.dumps(b)[:80]}"
    if isinstance(a, dict):
        for key in list(a) + [k for k in b if k not in a]:
            if key not in a or key not in b:
                return f"{path}.{key}: only in the {'base' if key in a else 'working tree'}"
            found = first_json_difference(a[key], b[key], f"{path}.{key}")
            if found:
                return found
        if list(a) != list(b):
            return f"{path}: keys in another order"
        return None
    if isinstance(a, list):
        for i, (x, y) in enumerate(zip(a, b)):
            found = first_json_difference(x, y, f"{path}[{i}]")
            if found:
                return found
        if len(a) != len(b):
            return f"{path}: {len(a)} vs {len(b)} entries"
        return None
    if a != b:
        return f"{path}: {json.dumps(a)[:80]} vs {json.dumps(b)[:80]}"
    return None


def differences():
    rc = (read(base, "rc"), read(new, "rc"))
    if rc[0] != rc[1]:
        yield f"exit code {rc[0].decode().strip()} vs {rc[1].decode().strip()}"
    err = (read(base, "stderr"), read(new, "stderr"))
    if err[0] != err[1]:
        lines = [e.decode(errors="replace").strip().splitlines() or [""] for e in err]
        yield f"stderr {lines[0][0][:80]!r} vs {lines[1][0][:80]!r}"
    plan = [read(side, "json") for side in (base, new)]
    if plan[0] is None or plan[1] is None:
        if plan[0] is not plan[1]:
            yield "a plan JSON written by one build only"
    else:
        blanked = [TIMING.sub(rb"\1null", p) for p in plan]
        if blanked[0] != blanked[1]:
            try:
                where = first_json_difference(*(json.loads(p) for p in blanked))
            except ValueError as e:
                where = f"not JSON: {e}"
            yield f"plan JSON ({where or 'same values, other bytes'})"
    csv = [read(side, "csv") for side in (base, new)]
    if csv[0] != csv[1]:
        if csv[0] is None or csv[1] is None:
            yield "a CSV written by one build only"
        else:
            rows = [c.splitlines() for c in csv]
            line = next((i for i, (x, y) in enumerate(zip(*rows)) if x != y), min(map(len, rows)))
            yield f"CSV (line {line + 1})"


found = list(differences())
print("DIFFERENT: " + "; ".join(found) if found else "same")
sys.exit(1 if found else 0)
EOF

# `--bound-budget 0` for a build that has the flag (captured first: `grep -q` on a pipe could
# end the writer early and fail the pipe).
bound_flags() {
  local help
  help=$("$1" plan --help)
  case "$help" in *--bound-budget*) echo "--bound-budget 0" ;; esac
}
read -r -a base_flags <<<"$(bound_flags "$base_bin")"
read -r -a new_flags <<<"$(bound_flags "$new_bin")"

# Runs one build on one scenario file: plan FILE --planner P [--bound-budget 0] -q --out --csv.
plan_with() {
  local bin=$1 file=$2 planner=$3 stem=$4
  local -a extra
  if [ "$bin" = "$base_bin" ]; then extra=("${base_flags[@]}"); else extra=("${new_flags[@]}"); fi
  set +e
  "$bin" plan "$file" --planner "$planner" "${extra[@]}" -q \
    --out "$stem.json" --csv "$stem.csv" >"$stem.stdout" 2>"$stem.stderr"
  echo $? >"$stem.rc"
  set -e
}

different=0
cases=0
report() {
  cases=$((cases + 1))
  printf '%-34s %s\n' "$1" "$2"
  case "$2" in same*) ;; *) different=$((different + 1)) ;; esac
}

# compare CASE BASE_FILE NEW_FILE: both planners, each on both builds.
compare() {
  local name=$1 base_file=$2 new_file=$3 planner started verdict
  for planner in paper global; do
    started=$SECONDS
    plan_with "$base_bin" "$base_file" "$planner" "$work/base/$name-$planner"
    plan_with "$new_bin" "$new_file" "$planner" "$work/new/$name-$planner"
    verdict=$(python3 "$work/compare.py" "$work/base" "$work/new" "$name-$planner") || true
    report "$name $planner" "$verdict ($((SECONDS - started)) s)"
  done
}

mapfile -t base_examples < <("$base_bin" scenario --list-examples | awk '{print $1}')
mapfile -t new_examples < <("$new_bin" scenario --list-examples | awk '{print $1}')
declare -A in_base=()
for name in "${base_examples[@]}"; do in_base[$name]=1; done
for name in "${new_examples[@]}"; do
  [ -n "${in_base[$name]:-}" ] || echo "$name: only in the working tree, not compared" >&2
done
for name in "${base_examples[@]}"; do
  "$base_bin" scenario --example "$name" >"$work/base/$name.toml"
  if ! "$new_bin" scenario --example "$name" >"$work/new/$name.toml" 2>"$work/new/$name.err"; then
    report "$name" "DIFFERENT: not an example of the working tree ($(head -1 "$work/new/$name.err"))"
    continue
  fi
  compare "$name" "$work/base/$name.toml" "$work/new/$name.toml"
done
for file in "$work"/sweep/sweep-*.toml; do
  [ -e "$file" ] || continue
  name=$(basename "$file" .toml)
  compare "$name" "$file" "$file"
done

if [ "$different" -gt 0 ]; then
  echo "$different of $cases cases DIFFERENT (outputs in $work)"
  exit 1
fi
echo "all $cases cases the same"
