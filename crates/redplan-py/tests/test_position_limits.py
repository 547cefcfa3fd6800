"""Planar joint position limits from Python, and a plan at a given speed with its torque headroom."""

import numpy as np
import pytest

import redplan


def test_a_planar_joint_stays_inside_its_position_limits() -> None:
    scenario = redplan.Scenario.default()
    scenario.set_link(2, position_min=-3.3, position_max=-2.0)
    plan = redplan.plan(scenario, "fixed")
    assert plan.certificate["ok"]
    low, high = plan.certificate["joint_range"][2]
    assert -3.3 <= low and high <= -2.0
    assert np.all((plan.q[:, 2] >= -3.3) & (plan.q[:, 2] <= -2.0))
    assert plan.scenario.to_dict()["arm"]["links"][2]["position_min"] == -3.3


def test_bad_position_limits_name_the_field() -> None:
    scenario = redplan.Scenario.default()
    with pytest.raises(redplan.ScenarioError, match=r"arm\.links\[2\]\.position_max"):
        scenario.set_link(2, position_min=1.0, position_max=0.5)
    with pytest.raises(redplan.ScenarioError, match=r"arm\.links\[1\]\.position_min"):
        scenario.set_link(1, position_min=float("nan"))


def test_limits_that_leave_no_way_raise_infeasible() -> None:
    scenario = redplan.Scenario.default()
    scenario.set_link(1, position_min=-0.1, position_max=0.1)
    with pytest.raises(redplan.InfeasibleError, match="joint 2"):
        redplan.plan(scenario, "fixed")


def test_a_plan_at_a_given_speed_has_the_most_torque_headroom() -> None:
    plan = redplan.plan(redplan.Scenario.default(), "paper", speed=0.8)
    worst = max(plan.certificate["max_torque_ratio"])
    assert plan.stats["headroom"] == pytest.approx(1.0 - worst, abs=1e-12)
    assert worst < 0.6
