"""Plan.export: the ur5-weld-line plan at 500 Hz as a ROS 2 JointTrajectory, checked by Pinocchio
(RNEA of the exported state against the exported effort, positions and speeds within the
URDF's limits) and read back by PyYAML as ROS 2 reads it; the tool orientation of the samples
against Pinocchio's forward kinematics; bad input and plans not at rest refused.

Today's plans start at the seam speed, so the exports use allow_moving_ends=True."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import redplan

pin: Any = pytest.importorskip("pinocchio")
yaml: Any = pytest.importorskip("yaml")

ROOT = Path(__file__).resolve().parents[3]
UR5_URDF = ROOT / "models" / "ur5.urdf"
WELD_LINE = ROOT / "examples" / "scenarios" / "ur5-weld-line.toml"
UR5_JOINTS = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
]
PERIOD = 0.002


@pytest.fixture(scope="module")
def plan() -> redplan.Plan:
    return redplan.plan(redplan.Scenario.from_file(WELD_LINE), "fixed")


@pytest.fixture(scope="module")
def model() -> Any:
    return pin.buildModelFromUrdf(str(UR5_URDF))


def chain(model: Any) -> tuple[list[int], list[int]]:
    """Configuration and velocity indices of the UR5's six joints in Pinocchio's model."""
    joints = [model.joints[model.getJointId(n)] for n in UR5_JOINTS]
    assert all(j.nq == 1 and j.nv == 1 for j in joints)
    return [j.idx_q for j in joints], [j.idx_v for j in joints]


def test_the_500_hz_export_agrees_with_pinocchio(plan: redplan.Plan, model: Any) -> None:
    text = plan.export("ros2-yaml", PERIOD, allow_moving_ends=True)
    assert text is not None
    msg = yaml.safe_load(text)
    assert msg["header"]["frame_id"] == "base_link"
    assert msg["joint_names"] == UR5_JOINTS == plan.joint_names
    points = msg["points"]
    ns = [p["time_from_start"]["sec"] * 10**9 + p["time_from_start"]["nanosec"] for p in points]
    assert ns == [k * 2_000_000 for k in range(len(points))]
    assert (len(points) - 1) * PERIOD <= plan.duration < len(points) * PERIOD
    # The JSON is the same message.
    assert json.loads(plan.export("ros2-json", PERIOD, allow_moving_ends=True) or "") == msg

    iq, iv = chain(model)
    data = model.createData()
    model.gravity.linear = np.array([0.0, 0.0, -9.81])
    lower = np.asarray(model.lowerPositionLimit)[iq]
    upper = np.asarray(model.upperPositionLimit)[iq]
    speed_max = np.asarray(model.velocityLimit)[iv]
    effort_max = np.asarray(model.effortLimit)[iv]
    worst = 0.0
    for p in points:
        for key in ("positions", "velocities", "accelerations", "effort"):
            assert all(isinstance(x, float) for x in p[key]), f"{key} must read as floats"
        q = pin.neutral(model)
        v = np.zeros(model.nv)
        a = np.zeros(model.nv)
        q[iq], v[iv], a[iv] = p["positions"], p["velocities"], p["accelerations"]
        tau = np.asarray(pin.rnea(model, data, q, v, a))[iv]
        worst = max(worst, float(np.max(np.abs(tau - p["effort"]) / effort_max)))
        assert np.all(np.abs(tau) <= effort_max)
        assert np.all(np.asarray(p["positions"]) >= lower) and np.all(np.asarray(p["positions"]) <= upper)
        # The plan keeps the URDF's speed limits (velocity_limits = true), to the certificate's
        # tolerance.
        assert np.all(np.abs(p["velocities"]) <= speed_max * (1 + 1e-3))
    assert worst < 1e-9, f"the exported effort differs from Pinocchio's RNEA by {worst:.3e} of the limits"


def test_the_samples_tool_orientation_is_pinocchios_fk(plan: redplan.Plan, model: Any) -> None:
    orientation = plan.orientation
    assert orientation is not None and orientation.shape == (len(plan), 4)
    iq, _ = chain(model)
    data = model.createData()
    tool = model.getFrameId("tool0")
    for row, q_chain in zip(orientation[::50], plan.q[::50]):
        q = pin.neutral(model)
        q[iq] = q_chain
        pin.framesForwardKinematics(model, data, q)
        # The tool offset of the scenario is a translation: the tool frame turns as tool0.
        expected = pin.Quaternion(data.oMf[tool].rotation).coeffs()  # [x, y, z, w]
        assert abs(abs(float(np.dot(row, expected))) - 1.0) < 1e-12
    # Unit quaternions, their sign continuous along the motion.
    assert np.allclose(np.linalg.norm(orientation, axis=1), 1.0)
    assert np.all(np.sum(orientation[1:] * orientation[:-1], axis=1) > 0.0)
    # A planar plan writes none.
    assert redplan.plan(redplan.Scenario.default(), "fixed").orientation is None


def test_the_csv_is_fixed_rate_with_the_joint_names(plan: redplan.Plan, tmp_path: Path) -> None:
    out = tmp_path / "ur5.csv"
    assert plan.export("csv", 0.004, path=out, allow_moving_ends=True) is None
    lines = out.read_text().splitlines()
    header = lines[0].split(",")
    assert header[:2] == ["t", "q_shoulder_pan_joint"] and header[-1] == "tau_wrist_3_joint"
    t = np.array([float(line.split(",")[0]) for line in lines[1:]])
    assert np.allclose(np.diff(t), 0.004, rtol=0, atol=1e-12) and t[0] == 0.0


def test_bad_input_and_moving_ends_are_refused(plan: redplan.Plan) -> None:
    with pytest.raises(redplan.InfeasibleError, match="does not start and end at rest"):
        plan.export("ros2-yaml", PERIOD)
    for period in (0.0, float("nan"), -PERIOD):
        with pytest.raises(redplan.ScenarioError, match="period") as info:
            plan.export("ros2-yaml", period, allow_moving_ends=True)
        assert info.value.field == "period"
    with pytest.raises(redplan.ScenarioError, match="format"):
        plan.export("xml", PERIOD, allow_moving_ends=True)  # type: ignore[arg-type]
