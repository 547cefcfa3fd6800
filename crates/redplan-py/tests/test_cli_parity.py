"""Planning from Python gives the same speed and arrays as the CLI for the same scenario."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any, Optional

import numpy as np
import pytest

import redplan

COLUMNS = ["t", "s", "x", "y", "eta", "rv", "ra", "ra_min", "ra_max"]
MATRICES = ["q", "qd", "qdd", "tau"]


def run_cli(
    binary: Path,
    scenario_file: Path,
    planner: str,
    out: Path,
    speed: Optional[float] = None,
) -> subprocess.CompletedProcess[str]:
    args = [str(binary), "plan", str(scenario_file), "--planner", planner, "--out", str(out)]
    args.append("--quiet")
    if speed is not None:
        args += ["--speed", repr(speed)]
    return subprocess.run(args, capture_output=True, text=True, timeout=600)


def assert_same_plan(plan: redplan.Plan, cli: dict[str, Any]) -> None:
    assert plan.planner == cli["planner"]
    assert plan.elbow == cli["elbow"]
    assert plan.speed == pytest.approx(cli["speed"], rel=1e-12)
    samples = cli["samples"]
    assert len(plan) == len(samples)
    for name in COLUMNS:
        expected = np.array([row[name] for row in samples])
        np.testing.assert_allclose(getattr(plan, name), expected, rtol=1e-9, atol=1e-12)
    for name in MATRICES:
        expected = np.array([row[name] for row in samples])
        np.testing.assert_allclose(getattr(plan, name), expected, rtol=1e-9, atol=1e-12)
    ours = plan.certificate
    theirs = cli["certificate"]
    assert ours["ok"] == theirs["ok"]
    np.testing.assert_allclose(ours["max_torque_ratio"], theirs["max_torque_ratio"], rtol=1e-9)
    assert plan.scenario.to_dict() == cli["scenario"]
    # The same code on the same numbers: the JSON is identical but for the search statistics and
    # the bound block (the CLI computes the bound within a time budget; a Python plan skips it
    # unless asked, `Plan.with_bound`).
    ours_all = plan.to_dict()
    ours_all.pop("stats")
    ours_all.pop("bound")
    theirs_all = dict(cli)
    theirs_all.pop("stats")
    theirs_all.pop("bound")
    assert ours_all == theirs_all


def edited_scenario() -> redplan.Scenario:
    """A scenario unlike the default: other limits, a heavier hand, a rounded-rectangle seam."""
    scenario = redplan.Scenario.default()
    scenario.name = "edited from Python"
    scenario.set_torque_limits([6.0, (-2.0, 3.0), 0.12])
    scenario.set_link(2, mass=0.06, inertia=1.2e-5)
    scenario.path = {
        "kind": "rounded_rectangle",
        "center": [0.25, 0.0],
        "width": 0.02,
        "height": 0.012,
        "corner_radius": 0.003,
    }
    return scenario


@pytest.mark.parametrize("planner", ["pinv", "fixed"])
@pytest.mark.parametrize("which", ["default", "edited"])
def test_python_plan_equals_cli_plan(
    redplan_bin: Path, tmp_path: Path, planner: str, which: str
) -> None:
    scenario = redplan.Scenario.default() if which == "default" else edited_scenario()
    scenario_file = tmp_path / "scenario.toml"
    scenario.save(scenario_file)
    out = tmp_path / "cli.json"
    result = run_cli(redplan_bin, scenario_file, planner, out)
    assert result.returncode == 0, result.stderr
    cli = json.loads(out.read_text())
    assert_same_plan(redplan.plan(scenario, planner), cli)


def test_paper_planner_equals_cli(redplan_bin: Path, tmp_path: Path) -> None:
    # A coarse search keeps this quick; the answer is still the paper planner's own.
    settings = {
        "speed_step": 0.1,
        "speed_resolution": 0.05,
        "eta_count": 12,
        "rv_count": 5,
        "densify_levels": 1,
        "dt": 5e-4,
    }
    scenario = redplan.Scenario.default().with_settings("paper", **settings)
    scenario_file = tmp_path / "scenario.json"
    scenario.save(scenario_file)
    out = tmp_path / "cli.json"
    result = run_cli(redplan_bin, scenario_file, "paper", out)
    assert result.returncode == 0, result.stderr
    cli = json.loads(out.read_text())
    plan = redplan.plan(redplan.Scenario.default(), "paper", **settings)
    assert_same_plan(plan, cli)


def test_one_speed_equals_cli(redplan_bin: Path, tmp_path: Path, pinv_plan: redplan.Plan) -> None:
    scenario = redplan.Scenario.default()
    scenario_file = tmp_path / "scenario.toml"
    scenario.save(scenario_file)
    speed = round(0.9 * pinv_plan.speed, 4)
    out = tmp_path / "cli.json"
    result = run_cli(redplan_bin, scenario_file, "pinv", out, speed=speed)
    assert result.returncode == 0, result.stderr
    plan = redplan.plan(scenario, "pinv", speed=speed)
    assert plan.speed == speed
    assert_same_plan(plan, json.loads(out.read_text()))


def test_infeasible_speed_fails_in_both(
    redplan_bin: Path, tmp_path: Path, pinv_plan: redplan.Plan
) -> None:
    scenario = redplan.Scenario.default()
    scenario_file = tmp_path / "scenario.toml"
    scenario.save(scenario_file)
    speed = round(1.3 * pinv_plan.speed, 4)
    result = run_cli(redplan_bin, scenario_file, "pinv", tmp_path / "cli.json", speed=speed)
    assert result.returncode == 1
    with pytest.raises(redplan.InfeasibleError):
        redplan.plan(scenario, "pinv", speed=speed)


def test_cli_plan_file_reads_back(redplan_bin: Path, tmp_path: Path) -> None:
    scenario_file = tmp_path / "scenario.toml"
    redplan.Scenario.default().save(scenario_file)
    out = tmp_path / "cli.json"
    assert run_cli(redplan_bin, scenario_file, "fixed", out).returncode == 0
    plan = redplan.Plan.from_json(out)
    assert_same_plan(plan, json.loads(out.read_text()))
