"""Planning spatial scenarios from Python: the built-in URDF examples plan, certified, with the
tool point on the 3D seam, the payload in the dynamics, and the CSV's x, y, z columns."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

import redplan


def test_the_torch_circle_plans_certified_with_the_tool_on_the_seam(tmp_path: Path) -> None:
    scenario = redplan.Scenario.example("ur5-torch-circle")
    plan = redplan.plan(scenario, planner="fixed")
    assert plan.feasible and plan.certificate["ok"]
    assert plan.speed > 0
    assert plan.q.shape == (len(plan), 6)
    # The 60 mm circle about (0.45, -0.12, 0.2) in the horizontal plane.
    radius = np.hypot(plan.x - 0.45, plan.y + 0.12)
    np.testing.assert_allclose(radius, 0.03, atol=1e-9)
    np.testing.assert_allclose(plan.z, 0.2, atol=1e-9)
    # The 5 kg torch makes a torque the binding limit.
    assert plan.torque_ratio.max() == pytest.approx(1.0, abs=plan.certificate["tolerance"])
    plan.to_csv(tmp_path / "plan.csv")
    with open(tmp_path / "plan.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0][:10] == ["t", "s", "x", "y", "z", "qx", "qy", "qz", "qw", "eta"]
    assert rows[0][-1] == "tau6"
    table = np.array(rows[1:], dtype=np.float64)
    np.testing.assert_allclose(table[:, 4], plan.z, rtol=1e-15)


def test_without_the_torch_the_same_seam_is_faster() -> None:
    scenario = redplan.Scenario.example("ur5-torch-circle")
    data = scenario.to_dict()
    del data["arm"]["urdf"]["payload"]
    light = redplan.Scenario.from_dict(data)
    heavy = redplan.plan(scenario, planner="fixed")
    free = redplan.plan(light, planner="fixed")
    assert free.speed > heavy.speed


def test_a_bad_payload_raises_a_scenario_error_naming_the_field() -> None:
    data = redplan.Scenario.example("ur5-torch-circle").to_dict()
    data["arm"]["urdf"]["payload"]["mass"] = -1.0
    with pytest.raises(redplan.ScenarioError, match=r"arm\.urdf\.payload\.mass"):
        redplan.plan(redplan.Scenario.from_dict(data), planner="fixed")


def test_the_tilted_circle_plans_certified_and_a_line_needs_a_plane_normal() -> None:
    scenario = redplan.Scenario.example("ur5-tilted-circle")
    data = scenario.to_dict()
    assert data["task"]["axis"] == "seam_normal"
    assert data["task"]["tilt"] == pytest.approx(np.radians(15.0), rel=1e-15)
    plan = redplan.plan(scenario, planner="fixed")
    assert plan.feasible and plan.certificate["ok"]
    np.testing.assert_allclose(np.hypot(plan.x - 0.45, plan.y + 0.12), 0.03, atol=1e-9)
    # The same seam-normal axis on a straight seam: the plane is not defined by a line.
    data["path"]["seam"] = {"kind": "line", "start": [0.45, -0.15, 0.2], "end": [0.45, 0.15, 0.2]}
    with pytest.raises(redplan.ScenarioError, match="task.plane_normal"):
        redplan.plan(redplan.Scenario.from_dict(data), planner="fixed")
