"""redplan.verify: the rapier replay from Python (rapier2d for a planar plan, rapier3d for a
spatial one), against the CLI's `redplan verify`."""

from __future__ import annotations

import re
import subprocess
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import redplan


@pytest.fixture(scope="module")
def pinv_replay(pinv_plan: redplan.Plan) -> redplan.Replay:
    return redplan.verify(pinv_plan)


def test_a_planned_motion_passes(pinv_plan: redplan.Plan, pinv_replay: redplan.Replay) -> None:
    replay = pinv_replay
    assert replay.ok, replay.failures
    assert replay.failures == []
    assert replay.within_limits
    assert np.all(replay.torque_difference < 0.01)
    assert np.all(replay.engine_torque_ratio <= 1.0 + replay.tolerance)
    assert replay.hand_drift < 1e-4
    assert replay.path_drift is not None and replay.path_drift < 1e-4
    assert replay.rotation_drift is None
    assert replay.kind == "planar" and replay.engine == "rapier2d" and replay.joint_names == []
    assert 0.0 <= replay.worst_drift_t <= pinv_plan.duration
    assert replay.steps >= len(pinv_plan) - 1
    # The engine's torques are the plan's (rapier shares no code with our RNEA).
    limits = np.array([min(-lo, hi) for lo, hi in pinv_plan.scenario.torque_limits])
    np.testing.assert_array_less(np.abs(replay.tau_engine - pinv_plan.tau) / limits, 0.01)
    # The open-loop replay starts at the planned state and ends near the planned hand.
    np.testing.assert_allclose(replay.q_replay[0], pinv_plan.q[0], atol=1e-12)
    hand_error = np.hypot(
        replay.hand_replay[:, 0] - pinv_plan.x, replay.hand_replay[:, 1] - pinv_plan.y
    )
    assert float(np.max(hand_error)) == pytest.approx(replay.hand_drift, rel=1e-9)


def test_arrays_have_the_right_shapes_and_dtype(
    pinv_plan: redplan.Plan, pinv_replay: redplan.Replay
) -> None:
    n, rows = pinv_plan.scenario.n_links, len(pinv_plan)
    shapes = {
        "torque_difference": (n,),
        "engine_torque_ratio": (n,),
        "joint_drift": (n,),
        "t": (rows,),
        "tau_engine": (rows, n),
        "q_replay": (rows, n),
        "hand_replay": (rows, 2),
    }
    for name, shape in shapes.items():
        array = getattr(pinv_replay, name)
        assert isinstance(array, np.ndarray), name
        assert array.dtype == np.float64, name
        assert array.shape == shape, name
        assert np.all(np.isfinite(array)), name
    np.testing.assert_array_equal(pinv_replay.t, pinv_plan.t)
    assert len(pinv_replay) == rows
    assert isinstance(pinv_replay.ok, bool) and isinstance(pinv_replay.steps, int)


def test_a_wrong_plan_is_caught(pinv_plan: redplan.Plan) -> None:
    # The plan's torques 5 % too large: rapier needs the true ones, and the scaled ones push
    # the arm off the path.
    data = pinv_plan.to_dict()
    for sample in data["samples"]:
        sample["tau"] = [1.05 * x for x in sample["tau"]]
    # Reading recomputes the certificate: a plan that claims to be certified is refused...
    with pytest.raises(redplan.ScenarioError, match="certificate"):
        redplan.Plan.from_dict(data)
    # ... and one that does not claim it is read as a motion, which rapier then judges.
    data["certificate"]["ok"] = False
    wrong = redplan.Plan.from_dict(data)
    assert not wrong.feasible
    replay = redplan.verify(wrong)
    assert not replay.ok
    assert float(np.max(replay.torque_difference)) > 0.01
    assert any("differs from the plan" in f for f in replay.failures), replay.failures
    assert "ok=False" in repr(replay)
    # The motion is the same, so the engine needs the same torques as for the true plan.
    np.testing.assert_allclose(replay.tau_engine, redplan.verify(pinv_plan).tau_engine)


def test_settings_and_bad_settings(fixed_plan: redplan.Plan) -> None:
    coarse = redplan.verify(fixed_plan, step=1e-4, substeps=4)
    assert coarse.settings["step"] == 1e-4 and coarse.settings["substeps"] == 4
    with pytest.raises(redplan.ScenarioError, match="replay.step"):
        redplan.verify(fixed_plan, step=-1.0)
    with pytest.raises(redplan.ScenarioError, match="replay.substeps"):
        redplan.verify(fixed_plan, substeps=0)
    with pytest.raises(redplan.ScenarioError, match="substeps"):
        redplan.verify(fixed_plan, substeps=-3)


def test_a_malformed_plan_is_a_scenario_error(pinv_plan: redplan.Plan) -> None:
    data = pinv_plan.to_dict()
    data["samples"] = data["samples"][:1]
    with pytest.raises(redplan.ScenarioError, match="samples"):
        redplan.verify(redplan.Plan.from_dict(data))


def test_to_dict_and_csv(tmp_path: Path, pinv_replay: redplan.Replay) -> None:
    data: dict[str, Any] = pinv_replay.to_dict()
    assert data["ok"] is True and data["failures"] == []
    assert data["torque_difference"] == pinv_replay.torque_difference.tolist()
    assert len(data["series"]) == len(pinv_replay)
    target = tmp_path / "replay.csv"
    pinv_replay.to_csv(target)
    assert target.read_text() == pinv_replay.to_csv_string()
    header = target.read_text().splitlines()[0]
    assert header == (
        "t,tau_engine1,tau_engine2,tau_engine3,q_replay1,q_replay2,q_replay3,hand_x,hand_y"
    )
    table = np.loadtxt(target, delimiter=",", skiprows=1)
    np.testing.assert_allclose(table[:, 1:4], pinv_replay.tau_engine, rtol=1e-15)
    text = repr(pinv_replay)
    assert text.startswith("Replay(ok=True") and "hand_drift=" in text


def _cli_verify(
    redplan_bin: Path, plan_file: Path, csv_file: Path, *extra: str
) -> subprocess.CompletedProcess[str]:
    """`redplan verify PLAN --csv CSV EXTRA...`, which must succeed."""
    result = subprocess.run(
        [str(redplan_bin), "verify", str(plan_file), "--csv", str(csv_file), *extra],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    return result


def _numbers(line: str) -> list[float]:
    return [float(x) for x in re.findall(r"joint \d+ ([-+0-9.eE]+)", line)]


def test_same_numbers_as_the_cli(
    tmp_path: Path, redplan_bin: Path, pinv_plan: redplan.Plan, pinv_replay: redplan.Replay
) -> None:
    plan_file, csv_file = tmp_path / "plan.json", tmp_path / "replay.csv"
    pinv_plan.to_json(plan_file)
    result = _cli_verify(redplan_bin, plan_file, csv_file)
    # The same code on the same plan file: the per-sample series is identical.
    ours = redplan.verify(redplan.Plan.from_json(plan_file))
    assert csv_file.read_text() == ours.to_csv_string() == pinv_replay.to_csv_string()
    # And the printed summary shows the same numbers (to its printed precision).
    lines = {line.split("  ")[1].strip(): line for line in result.stdout.splitlines()[2:]}
    assert _numbers(lines["torque difference"]) == pytest.approx(
        ours.torque_difference.tolist(), rel=5e-3
    )
    assert _numbers(lines["engine torque"]) == pytest.approx(
        ours.engine_torque_ratio.tolist(), abs=5e-7
    )
    assert _numbers(lines["joint drift"]) == pytest.approx(ours.joint_drift.tolist(), rel=5e-3)
    drift = re.search(
        r"hand ([0-9.e+-]+) m from plan \(worst at t = ([0-9.]+) s\), ([0-9.e+-]+) m from path",
        lines["open-loop drift"],
    )
    assert drift is not None, lines["open-loop drift"]
    assert float(drift.group(1)) == pytest.approx(ours.hand_drift, rel=5e-3)
    assert float(drift.group(2)) == pytest.approx(ours.worst_drift_t, abs=5e-7)
    assert ours.path_drift is not None
    assert float(drift.group(3)) == pytest.approx(ours.path_drift, rel=5e-3)
    assert f"{ours.steps} steps" in lines["integration"]
    assert lines["verdict"].split()[-1] == ("ok" if ours.ok else "FAILED")


def test_the_gil_is_released(pinv_plan: redplan.Plan) -> None:
    ticks = 0
    done = threading.Event()

    def tick() -> None:
        nonlocal ticks
        while not done.is_set():
            ticks += 1
            time.sleep(0.001)

    ticker = threading.Thread(target=tick)
    ticker.start()
    started = time.perf_counter()
    try:
        redplan.verify(pinv_plan, step=2e-6)  # finer steps: long enough to count ticks
    finally:
        done.set()
        ticker.join()
    elapsed = time.perf_counter() - started
    assert elapsed > 0.05, "the replay was too quick to tell"
    assert ticks >= 20, (ticks, elapsed)


# Light integration for the spatial replay: the engine's torques do not depend on it, and the
# open-loop replay refines its step by itself when the tool drifts.
SPATIAL_STEP, SPATIAL_SUBSTEPS = 1e-4, 4


@pytest.fixture(scope="module")
def weld_plan() -> redplan.Plan:
    return redplan.plan(redplan.Scenario.example("ur5-weld-line"), planner="fixed")


@pytest.fixture(scope="module")
def weld_replay(weld_plan: redplan.Plan) -> redplan.Replay:
    return redplan.verify(weld_plan, step=SPATIAL_STEP, substeps=SPATIAL_SUBSTEPS)


def test_a_spatial_plan_is_replayed_in_rapier3d(
    weld_plan: redplan.Plan, weld_replay: redplan.Replay
) -> None:
    replay = weld_replay
    assert replay.kind == "spatial" and replay.engine == "rapier3d"
    assert replay.ok, replay.failures
    n, rows = weld_plan.q.shape[1], len(weld_plan)
    assert n == 6 and len(replay.joint_names) == n
    # rapier3d, built from the same URDF, needs the plan's torques to 1e-6 of the effort limits.
    assert replay.limits["torque_agreement"] == 1e-6
    assert np.all(replay.torque_difference < 1e-6)
    # So its torque ratios are the plan's; they are reported, not judged.
    np.testing.assert_allclose(
        replay.engine_torque_ratio, np.abs(weld_plan.torque_ratio).max(axis=0), atol=1e-6
    )
    assert replay.within_limits is None and replay.tolerance is None
    # The open-loop tool stays on the planned one.
    assert replay.hand_drift < 1e-4
    assert replay.rotation_drift is not None and replay.rotation_drift < 1e-3
    assert replay.path_drift is None
    assert replay.hand_replay.shape == (rows, 3) and replay.q_replay.shape == (rows, n)
    np.testing.assert_array_equal(replay.t, weld_plan.t)
    tool_error = np.linalg.norm(
        replay.hand_replay - np.column_stack([weld_plan.x, weld_plan.y, weld_plan.z]), axis=1
    )
    assert float(np.max(tool_error)) < 1e-4
    assert "rotation_drift=" in repr(replay) and "path_drift" not in repr(replay)


def test_a_spatial_replay_matches_the_cli(
    tmp_path: Path, redplan_bin: Path, weld_plan: redplan.Plan, weld_replay: redplan.Replay
) -> None:
    plan_file, csv_file = tmp_path / "weld.json", tmp_path / "weld.csv"
    weld_plan.to_json(plan_file)
    result = _cli_verify(
        redplan_bin,
        plan_file,
        csv_file,
        "--replay-step",
        str(SPATIAL_STEP),
        "--replay-substeps",
        str(SPATIAL_SUBSTEPS),
    )
    assert "rapier3d replay" in result.stdout
    assert csv_file.read_text() == weld_replay.to_csv_string()
    header = csv_file.read_text().splitlines()[0].split(",")
    assert header[-3:] == ["tool_x", "tool_y", "tool_z"]
    data: dict[str, Any] = weld_replay.to_dict()
    assert data["kind"] == "spatial" and data["ok"] is True
    assert data["joint_names"] == weld_replay.joint_names
