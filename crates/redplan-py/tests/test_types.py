"""The dicts redplan returns have the keys and value types that redplan.types declares, and every
key it declares optional appears in some result (a key the core no longer writes fails here)."""

from __future__ import annotations

from typing import Any, get_type_hints

import pytest
from conftest import Conforms

import redplan
from redplan import types


@pytest.fixture(scope="module")
def results(conforms: Conforms) -> Conforms:
    check = conforms

    def check_plan(plan: redplan.Plan) -> None:
        check(plan.certificate, types.Certificate, "certificate")
        check(plan.stats, types.PlanStats, "stats")
        check(plan.bound, types.PlanBound, "bound")

    default = redplan.Scenario.default()
    pinv = redplan.plan(default, "pinv")
    check_plan(pinv)
    check_plan(pinv.with_bound(time_budget=1.0))
    # The global planner's competition, and a task it plans by time scaling alone.
    check_plan(redplan.plan(default, "global"))
    check_plan(redplan.plan(redplan.Scenario.example("planar3-held-angle"), "global"))
    # The certificate's blocks for torque-rate limits and for a model-error box.
    check_plan(redplan.plan(redplan.Scenario.example("paper-rate-limited"), "fixed"))
    boxed = redplan.Scenario.default()
    boxed.update({"planner": {"model_error": {"mass": 0.05, "com": 0.0, "inertia": 0.0}}})
    check_plan(redplan.plan(boxed, "fixed"))
    # A URDF arm: its joints' position limits give the certificate's joint ranges.
    check_plan(redplan.plan(redplan.Scenario.example("ur5-torch-circle"), "fixed"))
    # At a given speed: the headroom. From rest to rest: the seam's interval and the run block.
    check_plan(redplan.plan(default, "pinv", speed=0.5))
    rest = redplan.Scenario.default()
    rest.update({"run": {"ends": "rest"}})
    from_rest = redplan.plan(rest, "fixed")
    check_plan(from_rest)
    check(from_rest.run, types.RunTimes, "run")
    # From a given configuration and back: the transfers' intervals.
    home = redplan.Scenario.default()
    home.update({"run": {"ends": "rest", "start": [0.0, -1.2, 2.0], "end": [0.0, -1.2, 2.0]}})
    check(redplan.plan(home, "fixed").run, types.RunTimes, "run")
    # Obstacles: the certificate's clearance.
    post = redplan.Scenario.default()
    post.update(
        {
            "collision": {
                "clearance": 0.002,
                "link_radius": 0.004,
                "obstacles": [
                    {"name": "post", "shape": "circle", "position": [0.295, 0.03], "radius": 0.008}
                ],
            }
        }
    )
    check_plan(redplan.plan(post, "pinv"))
    # A speed too fast: the failure, and the failing motion's certificate.
    verdict = redplan.evaluate(default, "pinv", 1.5 * pinv.speed)
    assert verdict.failure is not None and verdict.motion is not None
    check(verdict.failure, types.SpeedFailure, "failure")
    check_plan(verdict.motion)
    check(redplan.bound(default, time_budget=0.5), types.BoundReport, "bound()")
    check(
        redplan.bound(default, time_budget=0.5, feasible=pinv.speed), types.BoundReport, "bound()"
    )
    weak = redplan.Scenario.default()
    weak.update({"arm": {"gravity": 9.81}})
    weak.set_torque_limits([0.01, 0.01, 0.001])
    for record in redplan.sweep([default, weak], "pinv", keep_plans=True):
        check(record, types.SweepRecord, "sweep")
    for record in redplan.sweep([default], "fixed"):
        check(record, types.SweepRecord, "sweep")
    # Blocks too slow to compute here (a proven bound) or needing a rare outcome (another
    # planner's motion winning the global competition), read from a plan file: the reader
    # refuses a key the core does not have.
    data = pinv.to_dict()
    data["stats"]["source"] = "paper"
    data["bound"] = {
        "upper_bound": 2.0 * pinv.speed,
        "gap": 0.5,
        "resolution": {"eta_cells": 64, "deta_cells": 32, "stages": 8},
        "time_s": 1.0,
        "time_budget_s": 1.0,
        "status": "proven",
        "why": "",
    }
    check_plan(redplan.Plan.from_dict(data))
    return conforms


# BoundPoint has no optional key: its keys are checked where a bound is proven (test_bound.py).
@pytest.mark.parametrize(
    "typed",
    [
        types.Certificate,
        types.PlanStats,
        types.RunTimes,
        types.Contender,
        types.PlanBound,
        types.Resolution,
        types.BoundReport,
        types.SpeedFailure,
        types.SweepRecord,
    ],
)
def test_every_declared_key_appears(results: Conforms, typed: Any) -> None:
    declared = set(get_type_hints(typed))
    missing = declared - results.seen[typed.__name__]
    assert not missing, missing
