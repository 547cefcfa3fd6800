"""redplan.bound: the proven upper bound on the hand speed."""

from __future__ import annotations

import pytest
from conftest import Conforms

import redplan


def speed_limited() -> redplan.Scenario:
    data = redplan.Scenario.default().to_dict()
    for link in data["arm"]["links"]:
        link["velocity_max"] = 12.0
    return redplan.Scenario.from_dict(data)


def test_the_bound_is_above_the_certified_speed(conforms: Conforms) -> None:
    scenario = speed_limited()
    report = redplan.bound(scenario, time_budget=600.0, eta_cells=64, deta_cells=32, stages=8, levels=1)
    conforms(report, redplan.types.BoundReport, "bound()")
    assert report["history"]
    bound = report["upper_bound"]
    assert bound is not None
    assert bound >= redplan.plan(scenario, "global").speed
    history = [p["bound"] for p in report["history"]]
    assert history == sorted(history, reverse=True) and history[-1] == bound
    assert report["resolution"] == {"eta_cells": 64, "deta_cells": 32, "stages": 8}


def test_bad_settings_raise_scenario_error() -> None:
    default = redplan.Scenario.default()
    with pytest.raises(redplan.ScenarioError, match="bound.eta_cells"):
        redplan.bound(default, eta_cells=1)
    with pytest.raises(redplan.ScenarioError, match="eta_cells"):
        redplan.bound(default, eta_cells=-3)
    with pytest.raises(redplan.ScenarioError, match="time_budget"):
        redplan.bound(default, time_budget=-1.0)
    with pytest.raises(redplan.ScenarioError, match="bound.passes"):
        redplan.bound(default, passes=0)


def test_a_plan_carries_its_bound_and_gap() -> None:
    scenario = speed_limited()
    plan = redplan.plan(scenario, "fixed")
    assert plan.bound["status"] == "skipped" and plan.bound["upper_bound"] is None
    bounded = plan.with_bound(time_budget=60.0)
    block = bounded.bound
    assert block["status"] == "proven", block
    assert block["upper_bound"] >= plan.speed
    assert block["gap"] == pytest.approx(1.0 - plan.speed / block["upper_bound"], abs=1e-12)
    # The plan itself is unchanged, its own timing included.
    assert bounded.speed == plan.speed and bounded.stats == plan.stats
    with pytest.raises(redplan.ScenarioError, match="time_budget"):
        plan.with_bound(time_budget=-1.0)
    with pytest.raises(redplan.ScenarioError, match="time_budget"):
        plan.with_bound(time_budget=float("nan"))


def test_a_known_speed_aims_the_bound_and_a_bad_one_is_refused() -> None:
    scenario = speed_limited()
    known = redplan.plan(scenario, "global").speed
    report = redplan.bound(
        scenario, time_budget=600.0, eta_cells=64, deta_cells=32, stages=8, levels=1, feasible=known
    )
    assert report["known_feasible"] == known
    # No speed at or below the known motion is tested, so none is ever claimed infeasible.
    assert report["upper_bound"] is not None and report["upper_bound"] > known
    assert all(p["bound"] > known for p in report["history"])
    assert redplan.bound(scenario, time_budget=0.5)["known_feasible"] is None
    held = redplan.bound(redplan.Scenario.example("planar3-held-angle"), time_budget=0.01)
    assert any("hand angle" in r for r in held["relaxed"]), held["relaxed"]
    for bad in (float("nan"), -1.0, 0.0, float("inf")):
        with pytest.raises(redplan.ScenarioError, match="feasible"):
            redplan.bound(scenario, feasible=bad)
