"""The Python API: scenarios, plans and their arrays, settings, the prohibited area, files."""

from __future__ import annotations

import copy
import csv
import json
import pickle
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import redplan

CSV_HEADER = (
    "t,s,x,y,eta,rv,ra,ra_min,ra_max,q1,q2,q3,qd1,qd2,qd3,qdd1,qdd2,qdd3,tau1,tau2,tau3"
)


def test_default_scenario_is_the_paper_arm(default_scenario: redplan.Scenario) -> None:
    assert default_scenario.n_links == 3
    assert default_scenario.link_lengths == [0.2, 0.15, 0.05]
    assert default_scenario.torque_limits == [(-6.4, 6.4), (-2.7, 2.7), (-0.1, 0.1)]
    assert default_scenario.path["kind"] == "circle"
    assert default_scenario.path_length == pytest.approx(2 * np.pi * 0.005)
    assert redplan.Scenario() == default_scenario


def test_scenario_round_trips(tmp_path: Path, default_scenario: redplan.Scenario) -> None:
    data = default_scenario.to_dict()
    assert redplan.Scenario.from_dict(data) == default_scenario
    assert redplan.Scenario(data) == default_scenario
    assert redplan.Scenario.from_toml(default_scenario.to_toml()) == default_scenario
    assert redplan.Scenario.from_json(default_scenario.to_json()) == default_scenario
    for name in ("s.toml", "s.json"):
        default_scenario.save(tmp_path / name)
        assert redplan.Scenario.from_file(tmp_path / name) == default_scenario
    assert json.loads(default_scenario.to_json()) == data


def test_editing_a_scenario() -> None:
    scenario = redplan.Scenario.default()
    original = scenario.copy()
    scenario.set_torque_limits([5.0, (-2.0, 3.0), 0.2])
    assert scenario.torque_limits == [(-5.0, 5.0), (-2.0, 3.0), (-0.2, 0.2)]
    scenario.set_link(1, mass=0.3, velocity_max=40.0)
    assert scenario.arm["links"][1]["mass"] == 0.3
    assert scenario.arm["links"][1]["velocity_max"] == 40.0
    scenario.set_link(1, velocity_max=None)
    assert "velocity_max" not in scenario.arm["links"][1]
    scenario.update({"arm": {"gravity": 9.81}, "planner": {"paper": {"dt": 1e-4}}})
    assert scenario.arm["gravity"] == 9.81
    assert scenario.planner["paper"]["dt"] == 1e-4
    assert scenario.planner["paper"]["eta_count"] == original.planner["paper"]["eta_count"]
    arm = scenario.arm
    arm["links"][0]["length"] = 0.21
    scenario.arm = arm
    assert scenario.link_lengths[0] == 0.21
    scenario.path = {"kind": "line", "start": [0.2, -0.01], "end": [0.2, 0.01]}
    assert scenario.path_length == pytest.approx(0.02)
    # NumPy values are accepted wherever numbers are.
    scenario.set_torque_limits(np.array([6.4, 2.7, 0.1]))
    scenario.path = {"kind": "circle", "center": np.array([0.25, 0.0]), "radius": np.float32(0.004)}
    assert scenario.path["radius"] == pytest.approx(0.004)
    assert original == redplan.Scenario.default()
    assert copy.deepcopy(scenario) == scenario


def test_settings_keywords_reach_the_planner_table(default_scenario: redplan.Scenario) -> None:
    paper = default_scenario.with_settings("paper", dt=1e-4, eta_count=24, elbow="negative")
    assert paper.planner["paper"]["dt"] == 1e-4
    assert paper.planner["paper"]["eta_count"] == 24
    assert paper.planner["elbow"] == "negative"
    plan = redplan.plan(default_scenario, "fixed", samples=200, eta_count=90)
    assert plan.scenario.planner["baseline"] == {"eta_count": 90, "samples": 200}
    assert default_scenario.planner["baseline"]["samples"] == 400


def test_plan_arrays(pinv_plan: redplan.Plan, fixed_plan: redplan.Plan) -> None:
    for plan in (pinv_plan, fixed_plan):
        n = len(plan)
        assert n > 100
        for name in ("t", "s", "x", "y", "eta", "rv", "ra", "ra_min", "ra_max"):
            array = getattr(plan, name)
            assert isinstance(array, np.ndarray)
            assert array.shape == (n,), name
            assert array.dtype == np.float64, name
        for name in ("q", "qd", "qdd", "tau", "torque_ratio"):
            array = getattr(plan, name)
            assert array.shape == (n, 3), name
            assert array.dtype == np.float64, name
        assert plan.feasible and plan.certificate["ok"]
        assert plan.speed > 0
        assert plan.s[0] == 0.0
        assert plan.s[-1] == pytest.approx(plan.scenario.path_length)
        np.testing.assert_allclose(plan.s, plan.speed * plan.t, atol=1e-12)
        assert plan.duration == pytest.approx(plan.scenario.path_length / plan.speed)
        assert plan.elbow in ("positive", "negative")
        # Samples within the limits, up to the certificate's tolerance.
        assert plan.torque_ratio.max() <= 1.0 + plan.certificate["tolerance"]
        # Ra within [F, G], up to the same tolerance on the width of the interval.
        slack = plan.certificate["tolerance"] * (plan.ra_max - plan.ra_min)
        assert np.all(plan.ra_min <= plan.ra_max)
        assert np.all(plan.ra >= plan.ra_min - slack)
        assert np.all(plan.ra <= plan.ra_max + slack)


def test_plan_files_round_trip(tmp_path: Path, pinv_plan: redplan.Plan) -> None:
    pinv_plan.to_json(tmp_path / "plan.json")
    back = redplan.Plan.from_json(tmp_path / "plan.json")
    assert back.to_dict() == pinv_plan.to_dict()
    np.testing.assert_array_equal(back.tau, pinv_plan.tau)
    assert redplan.Plan.from_dict(pinv_plan.to_dict()).to_dict() == pinv_plan.to_dict()
    pinv_plan.to_csv(tmp_path / "plan.csv")
    with open(tmp_path / "plan.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert ",".join(rows[0]) == CSV_HEADER
    table = np.array(rows[1:], dtype=np.float64)
    assert table.shape == (len(pinv_plan), 21)
    np.testing.assert_allclose(table[:, 0], pinv_plan.t, rtol=1e-15)
    np.testing.assert_allclose(table[:, 18:21], pinv_plan.tau, rtol=1e-15)
    data = pinv_plan.to_dict()
    assert data["speed"] == pinv_plan.speed
    assert len(data["samples"]) == len(pinv_plan)


def test_speed_verdict(pinv_plan: redplan.Plan, default_scenario: redplan.Scenario) -> None:
    slower = 0.8 * pinv_plan.speed
    verdict = redplan.evaluate(default_scenario, "pinv", slower)
    assert verdict.feasible and verdict.failure is None
    assert verdict.plan is not None and verdict.plan.speed == slower
    assert verdict.motion is not None and verdict.motion.feasible
    # The same profile, slower: torques scale with v^2 in a horizontal plane.
    ratio = max(verdict.plan.certificate["max_torque_ratio"])
    assert ratio == pytest.approx(0.64 * max(pinv_plan.certificate["max_torque_ratio"]), rel=1e-3)


def test_prohibited_area_shapes(default_scenario: redplan.Scenario) -> None:
    eta = np.linspace(-np.pi, np.pi, 7)
    rv = np.linspace(-50.0, 50.0, 5)
    one = redplan.prohibited_area(default_scenario, 0.01, 0.8, eta, rv)
    assert one.F.shape == one.G.shape == one.prohibited.shape == (7, 5)
    assert one.F.dtype == np.float64 and one.prohibited.dtype == np.bool_
    assert one.s == 0.01
    s = np.linspace(0.0, default_scenario.path_length, 4)
    many = redplan.prohibited_area(default_scenario, s, 0.8, list(eta), list(rv), elbow="negative")
    assert many.F.shape == (4, 7, 5)
    np.testing.assert_array_equal(many.s, s)
    assert many.elbow == "negative"
    lower = redplan.prohibited_area(default_scenario, s[1], 0.8, eta, rv, elbow="negative")
    np.testing.assert_array_equal(many.F[1], lower.F)
    # Prohibited exactly where F > G (the arm reaches every state here).
    np.testing.assert_array_equal(many.prohibited, many.F > many.G)


def test_prohibited_area_at_the_plan_states_gives_ra_min_and_ra_max(fixed_plan: redplan.Plan) -> None:
    scenario = fixed_plan.scenario
    for k in range(0, len(fixed_plan), 97):
        b = redplan.prohibited_area(
            scenario,
            float(fixed_plan.s[k]),
            fixed_plan.speed,
            [fixed_plan.eta[k]],
            [fixed_plan.rv[k]],
            elbow=fixed_plan.elbow,
        )
        assert not b.prohibited[0, 0]
        assert b.F[0, 0] == pytest.approx(fixed_plan.ra_min[k], rel=1e-9, abs=1e-9)
        assert b.G[0, 0] == pytest.approx(fixed_plan.ra_max[k], rel=1e-9, abs=1e-9)


def test_planning_releases_the_gil(default_scenario: redplan.Scenario) -> None:
    done = threading.Event()

    def work() -> None:
        redplan.plan(default_scenario, "pinv")
        done.set()

    worker = threading.Thread(target=work)
    ticks = 0
    started = time.perf_counter()
    worker.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    worker.join()
    elapsed = time.perf_counter() - started
    # With the GIL held through the planning (0.1 s or more) this thread could not tick
    # meanwhile; released, it ticks about once a millisecond.
    assert elapsed > 0.05, "the planning was too quick to tell"
    assert ticks >= 20, (ticks, elapsed)


def test_reprs(pinv_plan: redplan.Plan, default_scenario: redplan.Scenario) -> None:
    assert "pinv" in repr(pinv_plan) and "feasible=True" in repr(pinv_plan)
    assert "circle" in repr(default_scenario)
    assert redplan.PLANNERS == ["paper", "global", "pinv", "fixed"]


def test_pickle(pinv_plan: redplan.Plan, default_scenario: redplan.Scenario) -> None:
    assert pickle.loads(pickle.dumps(default_scenario)) == default_scenario
    back = pickle.loads(pickle.dumps(pinv_plan))
    assert back.to_dict() == pinv_plan.to_dict()
    assert redplan.Plan.from_json_string(pinv_plan.to_json_string()).speed == pinv_plan.speed


def test_global_planner_beats_the_paper_figure_and_loops_when_asked() -> None:
    scenario = redplan.Scenario.default()
    best = redplan.plan(scenario, "global")
    assert best.planner == "global"
    assert best.certificate["ok"]
    assert best.speed >= 1.12
    looping = redplan.plan(scenario, "global", periodic=True)
    assert looping.certificate["ok"]
    assert looping.certificate["periodic_gap"] <= 1e-6
    # The loop closes: the end configuration is the start's, up to whole turns of each joint.
    turns = (looping.q[-1] - looping.q[0]) / (2 * np.pi)
    assert np.allclose(turns, np.round(turns), atol=1e-6)
    assert np.allclose(looping.qd[-1], looping.qd[0], rtol=1e-6, atol=1e-6)
