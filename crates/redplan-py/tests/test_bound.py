"""redplan.bound: the proven upper bound on the hand speed."""

from __future__ import annotations

import pytest

import redplan


def speed_limited() -> redplan.Scenario:
    data = redplan.Scenario.default().to_dict()
    for link in data["arm"]["links"]:
        link["velocity_max"] = 12.0
    return redplan.Scenario.from_dict(data)


def test_the_bound_is_above_the_certified_speed() -> None:
    scenario = speed_limited()
    report = redplan.bound(scenario, time_budget=600.0, eta_cells=64, deta_cells=32, stages=8, levels=1)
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
