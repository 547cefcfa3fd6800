"""Tasks through the seam from Python: the named examples, a 4-link nozzle, no redundancy."""

from __future__ import annotations

import pytest

import redplan


def test_the_examples_are_listed_and_built_by_name() -> None:
    names = [name for name, _ in redplan.Scenario.examples()]
    assert names[0] == "paper"
    assert "planar4-nozzle" in names and "planar3-held-angle" in names
    assert redplan.Scenario.example("paper").to_json() == redplan.Scenario.default().to_json()
    with pytest.raises(redplan.ScenarioError, match="example"):
        redplan.Scenario.example("no-such-example")


def test_the_nozzle_plans_with_four_joints_and_holds_its_angle() -> None:
    scenario = redplan.Scenario.example("planar4-nozzle")
    plan = redplan.plan(scenario, "fixed")
    assert plan.certificate["ok"]
    assert plan.q.shape[1] == 4
    # The nozzle keeps its angle to the tangent of the circle: the hand angle (the sum of all
    # four joints) turns by one full turn over the seam, as the tangent does.
    turn = plan.q[-1].sum() - plan.q[0].sum()
    assert abs(abs(turn) - 2 * 3.141592653589793) < 1e-6


def test_a_task_without_redundancy_is_planned_by_time_scaling() -> None:
    scenario = redplan.Scenario.example("planar3-held-angle")
    plan = redplan.plan(scenario, "global")
    assert plan.certificate["ok"]
    assert "time scaling" in plan.stats["method"]
