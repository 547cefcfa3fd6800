#!/usr/bin/env python3
"""Where the global planner's time goes: per-phase work and time of `redplan plan --planner global`.

Runs each scenario with REDPLAN_TRACE_GLOBAL set and sums the trace's phases: speed rounds, the
dynamic programme's stage expansions, the refinement's linear programmes (LPs) and the poses
(inverse kinematics) solved, work that does not depend on the machine's load, and wall times.
Prints a markdown table (docs/benchmarks.md, "Where the global planner's time goes").

    python3 scripts/global-phases.py [--redplan target/release/redplan] FILE...

FILE is a scenario file or `default` (the embedded default scenario).
"""

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

PHASE = re.compile(r"^trace (?P<phase>[a-z ]+): (?P<time>[0-9.]+) s, (?P<evals>[0-9]+) evaluations, (?P<what>.*)$")


def trace(redplan, scenario):
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "plan.json")
        args = [redplan, "plan"]
        if scenario != "default":
            args.append(scenario)
        args += ["--planner", "global", "-q", "--bound-budget", "0", "--out", out]
        env = dict(os.environ, REDPLAN_TRACE_GLOBAL="1")
        run = subprocess.run(args, env=env, capture_output=True, text=True, check=False)
        if run.returncode != 0:
            sys.exit(f"{scenario}: exit {run.returncode}: {run.stderr[-400:]}")
        with open(out, encoding="utf-8") as f:
            plan = json.load(f)
    row = {"rounds": 0, "expansions": 0, "lps": 0, "dp_s": 0.0, "polish_s": 0.0, "evals": 0}
    for line in run.stderr.splitlines():
        m = PHASE.match(line)
        if not m:
            continue
        phase, what = m["phase"], m["what"]
        if phase == "round":
            row["rounds"] += 1
        elif phase == "dp":
            row["expansions"] += int(re.search(r"([0-9]+) expansions", what)[1])
            row["dp_s"] += float(m["time"])
        elif phase in ("polish", "refine other motion"):
            row["lps"] += int(re.search(r"([0-9]+) LPs", what)[1])
            row["polish_s"] += float(m["time"])
        elif phase == "own search":
            row["own_s"] = float(m["time"])
            row["evals"] = int(m["evals"])
    row["speed"] = plan["speed"]
    row["own_speed"] = plan["stats"].get("own_speed")
    row["wall_s"] = plan["stats"]["wall_time_s"]
    return row


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--redplan", default="target/release/redplan")
    parser.add_argument("files", nargs="+")
    a = parser.parse_args()
    print(
        "| scenario | speed rounds | DP expansions | LPs | poses solved (own search) "
        "| DP s | refinement s | own search s | plan s | own speed (m/s) | speed (m/s) |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for f in a.files:
        r = trace(a.redplan, f)
        name = os.path.basename(f).removesuffix(".toml")
        print(
            f"| {name} | {r['rounds']} | {r['expansions']} | {r['lps']} | {r['evals']} "
            f"| {r['dp_s']:.2f} | {r['polish_s']:.2f} | {r.get('own_s', 0.0):.2f} | {r['wall_s']:.2f} "
            f"| {r['own_speed']:.4f} | {r['speed']:.4f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
