"""Plans the default scenario (the paper's arm and 5 mm circle) with every planner, prints a
comparison, replays the fastest plan in the rapier2d physics engine, and saves the paper's figures
for it (Figs. 4-9 and 11).

    python examples/plan_default.py --out figures-py          # full settings (the paper planner
                                                            # takes a few seconds)
    python examples/plan_default.py --out figures-py --quick  # coarse paper search, for a smoke test

Needs `pip install ./crates/redplan-py[plot]`.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import redplan
import redplan.plot

QUICK_PAPER_SETTINGS: dict[str, Any] = {
    "speed_step": 0.1,
    "speed_resolution": 0.02,
    "eta_count": 16,
    "rv_count": 9,
    "densify_levels": 1,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("figures-py"), help="figure directory")
    parser.add_argument("--scenario", type=Path, help="scenario file (default: the paper's)")
    parser.add_argument("--quick", action="store_true", help="coarse paper-planner search")
    args = parser.parse_args()

    scenario = (
        redplan.Scenario.from_file(args.scenario) if args.scenario else redplan.Scenario.default()
    )
    print(f"scenario: {scenario.name}")
    plans: dict[str, redplan.Plan] = {}
    print(f"{'planner':8} {'speed m/s':>10} {'elbow':>9} {'time s':>7}  worst |tau|/limit per joint")
    for planner in redplan.PLANNERS:
        settings = QUICK_PAPER_SETTINGS if (args.quick and planner == "paper") else {}
        started = time.perf_counter()
        try:
            plan = redplan.plan(scenario, planner, **settings)  # type: ignore[arg-type]
        except redplan.RedplanError as error:
            print(f"{planner:8} {'-':>10} {'-':>9} {time.perf_counter() - started:7.2f}  {error}")
            continue
        wall = time.perf_counter() - started
        ratios = ", ".join(f"{r:.4f}" for r in plan.certificate["max_torque_ratio"])
        print(f"{planner:8} {plan.speed:10.4f} {plan.elbow:>9} {wall:7.2f}  {ratios}")
        plans[planner] = plan

    if not plans:
        raise SystemExit("no planner found a motion")
    best = max(plans.values(), key=lambda p: p.speed)
    print(f"\nfastest: {best.planner} at {best.speed:.4f} m/s")
    for name, plan in plans.items():
        if plan is not best:
            print(f"  {best.planner} is {100 * (best.speed / plan.speed - 1):+.1f} % faster than {name}")

    # The paper's Fig. 8: the pseudo-inverse controller at the fastest speed.
    verdict = redplan.evaluate(scenario, "pinv", best.speed)
    if verdict.motion is not None:
        worst = max(verdict.motion.certificate["max_torque_ratio"])
        state = "keeps" if verdict.feasible else "breaks"
        print(
            f"pseudo-inverse at {best.speed:.4f} m/s {state} the limits "
            f"(worst |tau|/limit {worst:.3f})"
        )

    # The paper's Fig. 11 check: an independent engine replays the fastest plan.
    started = time.perf_counter()
    replay = redplan.verify(best)
    wall = time.perf_counter() - started
    differences = ", ".join(f"{100 * d:.3f} %" for d in replay.torque_difference)
    print(
        f"rapier2d replay of {best.planner}: {'ok' if replay.ok else 'FAILED'} "
        f"({wall:.2f} s); torque difference {differences} of the limits, "
        f"open-loop hand drift {replay.hand_drift:.2e} m"
    )
    for failure in replay.failures:
        print(f"  {failure}")
    files = redplan.plot.paper_figures(best, args.out, compare=verdict.motion, replay=replay)
    for name, plan in plans.items():
        if plan is not best:
            redplan.plot.joint_torques(plan, file=args.out / f"{name}_joint_torques.png")
    print(f"\nfigures in {args.out}/:")
    for path in sorted(args.out.glob("*.png")):
        print(f"  {path.name}")
    assert all(p.is_file() for p in files.values())


if __name__ == "__main__":
    main()
