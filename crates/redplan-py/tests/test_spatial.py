"""redplan.SpatialArm against Pinocchio on the same URDF files.

The Franka Panda and the UR5 come from the ``example-robot-data`` package; the repository's UR5
fixture and made-up 7-axis arm (oblique axes, rotated inertial frames, fixed joints with mass on
the chain, fingers and a camera off it) are those of the Rust tests. Torques (RNEA, any gravity),
the mass matrix (CRBA), the tool pose, the Jacobian of the tool frame and its classical
acceleration at qdd = 0 (Jdot qd) agree to 1e-9. Pinocchio keeps
the joints off the chain (the fingers) as joints; held at their locked position with zero velocity
and acceleration, they are the rigid lumps redplan makes of them. Pinocchio reads the URDF's
``<mimic>`` tags itself (``mimic=True``): the Panda's second finger follows the first, which alone
is locked, so both libraries must apply the rule to agree.
"""

from __future__ import annotations

import importlib.metadata
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import redplan

pin: Any = pytest.importorskip("pinocchio")

TOL = 1e-9
REPO_DATA = Path(__file__).resolve().parents[2] / "redplan-core" / "tests" / "data"
REPO_ARM7 = REPO_DATA / "arm7.urdf"


def robot_file(suffix: str) -> Path:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    for f in dist.files or []:
        if str(f).endswith(suffix):
            return Path(str(dist.locate_file(f)))
    raise AssertionError(f"example-robot-data has no file ending in {suffix}")


class Reference:
    """Pinocchio's model of the same URDF, with the chain's joints picked out by name."""

    def __init__(
        self,
        path: Path,
        arm: redplan.SpatialArm,
        tool_frame: str,
        offset: Any,
        locked: dict[str, float],
    ) -> None:
        # mimic=True: a mimic joint is no configuration of its own but follows its joint, as the
        # URDF means it (redplan derives its locked position from the same rule).
        self.model = pin.buildModelFromUrdf(str(path), mimic=True)
        self.data = self.model.createData()
        self.arm = arm
        # Velocity indices of the chain's joints, and their configuration indices (a continuous
        # joint is (cos q, sin q) in Pinocchio).
        self.idx: list[int] = []
        self.idx_q: list[tuple[int, int]] = []
        for name in arm.joint_names:
            joint = self.model.joints[self.model.getJointId(name)]
            assert joint.nv == 1 and joint.nq in (1, 2)
            self.idx.append(joint.idx_v)
            self.idx_q.append((joint.idx_q, joint.nq))
        self.rest = pin.neutral(self.model)
        for name, value in locked.items():
            self.rest[self.model.joints[self.model.getJointId(name)].idx_q] = value
        frame = self.model.frames[self.model.getFrameId(tool_frame)]
        self.joint = frame.parentJoint
        self.placement = frame.placement * offset

    def full(self, x: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
        """Joint velocities (base None) or configurations (base: the rest configuration)."""
        if base is None:
            out = np.zeros(self.model.nv)
            out[self.idx] = x
            return out
        out = base.copy()
        for (i, nq), value in zip(self.idx_q, x):
            if nq == 1:
                out[i] = value
            else:
                out[i : i + 2] = [np.cos(value), np.sin(value)]
        return out

    def rnea(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, gravity: np.ndarray) -> np.ndarray:
        self.model.gravity.linear = gravity
        tau = pin.rnea(self.model, self.data, self.full(q, self.rest), self.full(qd), self.full(qdd))
        return np.asarray(tau)[self.idx]

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        m = np.asarray(pin.crba(self.model, self.data, self.full(q, self.rest)))
        m = np.triu(m) + np.triu(m, 1).T
        return m[np.ix_(self.idx, self.idx)]

    def tool_pose(self, q: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(self.model, self.data, self.full(q, self.rest))
        return np.asarray((self.data.oMi[self.joint] * self.placement).homogeneous)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        pin.computeJointJacobians(self.model, self.data, self.full(q, self.rest))
        jac = pin.getFrameJacobian(
            self.model, self.data, self.joint, self.placement, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        return np.asarray(jac)[:, self.idx]

    def jdot_qd(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        full_q = self.full(q, self.rest)
        zero = np.zeros(self.model.nv)
        pin.forwardKinematics(self.model, self.data, full_q, self.full(qd), zero)
        acc = pin.getFrameClassicalAcceleration(
            self.model, self.data, self.joint, self.placement, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        return np.concatenate([acc.linear, acc.angular])


# The UR5's chain to its flange, from example-robot-data and as the fixture of this repository.
UR5: dict[str, Any] = dict(tool="tool0", efforts=[150, 150, 150, 28, 28, 28], locked={}, lumped={"ee_link"})

CASES = {
    "panda": dict(
        repo=None,
        file="panda_description/urdf/panda.urdf",
        base="panda_link0",
        tool="panda_hand_tcp",
        efforts=[87, 87, 87, 87, 12, 12, 12],
        # panda_finger_joint2 mimics panda_finger_joint1: it follows to 0.03.
        locked={"panda_finger_joint1": 0.03},
        lumped={"panda_leftfinger", "panda_rightfinger"},
    ),
    "ur5": dict(repo=None, file="ur_description/urdf/ur5_robot.urdf", base="world", **UR5),
    "ur5_fixture": dict(repo="ur5.urdf", base="base_link", **UR5),
    "arm7": dict(
        repo="arm7.urdf",
        base="world",
        tool="tcp",
        efforts=[90, 90, 80, 80, 15, 12, 12],
        locked={"left_finger_joint": 0.02, "camera_joint": 0.3},
        lumped={"left_finger", "right_finger", "camera"},
    ),
}

OFFSET_XYZ = [0.01, -0.02, 0.05]
OFFSET_RPY = [0.3, -0.2, 0.1]


# An arm of a case, its pinocchio reference and the case.
Pair = tuple[redplan.SpatialArm, Reference, dict[str, Any]]


@pytest.fixture(params=sorted(CASES))
def pair(request: pytest.FixtureRequest) -> Pair:
    case = CASES[request.param]
    path = REPO_DATA / case["repo"] if case["repo"] else robot_file(case["file"])
    arm = redplan.SpatialArm.from_urdf(
        path,
        case["base"],
        case["tool"],
        tool_xyz=OFFSET_XYZ,
        tool_rpy=OFFSET_RPY,
        locked=case["locked"],
    )
    offset = pin.SE3(pin.rpy.rpyToMatrix(*OFFSET_RPY), np.array(OFFSET_XYZ))
    return arm, Reference(path, arm, case["tool"], offset, case["locked"]), case


def samples(n: int, count: int = 8) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(1234 + n)
    return [
        (rng.uniform(-2.5, 2.5, n), rng.uniform(-2.0, 2.0, n), rng.uniform(-4.0, 4.0, n))
        for _ in range(count)
    ]


def test_limits_and_lumps(pair: Pair) -> None:
    arm, ref, case = pair
    assert arm.dof == len(case["efforts"])
    np.testing.assert_array_equal(arm.effort_limits, case["efforts"])
    np.testing.assert_array_equal(arm.velocity_limits, np.asarray(ref.model.velocityLimit)[ref.idx])
    np.testing.assert_array_equal(arm.effort_limits, np.asarray(ref.model.effortLimit)[ref.idx])
    # Position limits of the revolute joints (Pinocchio keeps none for a continuous joint).
    for k, (iq, nq) in enumerate(ref.idx_q):
        if nq == 1:
            assert arm.lower_limits[k] == ref.model.lowerPositionLimit[iq]
            assert arm.upper_limits[k] == ref.model.upperPositionLimit[iq]
        else:
            assert arm.lower_limits[k] == -np.inf and arm.upper_limits[k] == np.inf
    assert set(arm.lumped_links) == case["lumped"]


def test_rnea_matches_pinocchio(pair: Pair) -> None:
    arm, ref, _ = pair
    worst = 0.0
    for q, qd, qdd in samples(arm.dof):
        for gravity in ([0.0, 0.0, -9.81], [1.2, -0.7, -9.3], [0.0, 0.0, 0.0]):
            ours = arm.rnea(q, qd, qdd, gravity=gravity)
            theirs = ref.rnea(q, qd, qdd, np.array(gravity))
            worst = max(worst, float(np.max(np.abs(ours - theirs))))
    assert worst < TOL, f"RNEA differs from pinocchio by {worst:.3e} N m"


def test_mass_matrix_matches_pinocchio(pair: Pair) -> None:
    arm, ref, _ = pair
    for q, _, _ in samples(arm.dof):
        np.testing.assert_allclose(arm.mass_matrix(q), ref.mass_matrix(q), rtol=0, atol=TOL)


def test_tool_pose_and_jacobian_match_pinocchio(pair: Pair) -> None:
    arm, ref, _ = pair
    for q, qd, _ in samples(arm.dof):
        np.testing.assert_allclose(arm.tool_pose(q), ref.tool_pose(q), rtol=0, atol=TOL)
        np.testing.assert_allclose(arm.jacobian(q), ref.jacobian(q), rtol=0, atol=TOL)
        np.testing.assert_allclose(arm.jdot_qd(q, qd), ref.jdot_qd(q, qd), rtol=0, atol=TOL)


def test_refusals_are_scenario_errors(tmp_path: Path) -> None:
    with pytest.raises(redplan.ScenarioError, match="nonexistent"):
        redplan.SpatialArm.from_urdf(tmp_path / "nonexistent.urdf", "a", "b")
    with pytest.raises(redplan.ScenarioError, match="prismatic"):
        redplan.SpatialArm.from_urdf(REPO_ARM7, "base", "left_finger")
    with pytest.raises(redplan.ScenarioError, match=r"chain\.tool_link"):
        redplan.SpatialArm.from_urdf(REPO_ARM7, "base", "nope")
    with pytest.raises(redplan.ScenarioError, match="tool_xyz"):
        redplan.SpatialArm.from_urdf(REPO_ARM7, "base", "tcp", tool_xyz=[1.0, 2.0])
    arm = redplan.SpatialArm.from_urdf(REPO_ARM7, "base", "tcp")
    with pytest.raises(redplan.ScenarioError, match="q"):
        arm.tool_pose([0.0] * 6)
    with pytest.raises(redplan.ScenarioError, match=r"qdd\[1\]"):
        arm.rnea([0.0] * 7, [0.0] * 7, [0.0, float("nan")] + [0.0] * 5)


UR5_MODEL = Path(__file__).resolve().parents[3] / "models" / "ur5.urdf"


def ur5_limited(tmp_path: Path, joint: str, lower: float, upper: float) -> tuple[Path, redplan.Scenario]:
    """The built-in UR5 with one joint's position limits changed, and the ur5-weld-line scenario
    on it."""
    text = UR5_MODEL.read_text()
    at = text.index(f'<joint name="{joint}"')
    start = text.index("<limit", at)
    end = text.index("/>", start) + 2
    limit = re.sub(r'lower="[^"]*"', f'lower="{lower}"', text[start:end])
    limit = re.sub(r'upper="[^"]*"', f'upper="{upper}"', limit)
    path = tmp_path / f"ur5-{joint}.urdf"
    path.write_text(text[:start] + limit + text[end:])
    data = redplan.Scenario.example("ur5-weld-line").to_dict()
    del data["arm"]["urdf"]["model"]
    data["arm"]["urdf"]["file"] = str(path)
    return path, redplan.Scenario.from_dict(data)


def chain_limits(path: Path, names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio's position limits of the chain's joints, read from the URDF file."""
    model = pin.buildModelFromUrdf(str(path))
    rows = [model.joints[model.getJointId(n)].idx_q for n in names]
    return np.asarray(model.lowerPositionLimit)[rows], np.asarray(model.upperPositionLimit)[rows]


def test_plans_keep_the_joint_limits_pinocchio_reads_from_the_urdf(tmp_path: Path) -> None:
    free = redplan.plan(redplan.Scenario.example("ur5-weld-line"))
    path, limited = ur5_limited(tmp_path, "wrist_3_joint", -3.14159265359, 3.14159265359)
    names = redplan.SpatialArm.from_urdf(path, "base_link", "tool0").joint_names
    lower, upper = chain_limits(path, names)
    assert lower[5] == pytest.approx(-np.pi) and upper[5] == pytest.approx(np.pi)
    # Without the limit the fastest motion turns the last joint past -pi ...
    assert free.feasible and free.q[:, 5].min() < lower[5]
    plan = redplan.plan(limited)
    # ... with it, the plan keeps every joint within Pinocchio's limits, certified.
    assert plan.feasible and plan.certificate["ok"]
    assert np.all(plan.q >= lower) and np.all(plan.q <= upper)
    ranges = np.asarray(plan.certificate["joint_range"])
    # The ranges cover the samples and the motion between them.
    assert np.all(ranges[:, 0] <= plan.q.min(axis=0)) and np.all(ranges[:, 1] >= plan.q.max(axis=0))
    assert np.all(ranges[:, 0] >= lower) and np.all(ranges[:, 1] <= upper)


def test_an_elbow_limit_no_roll_can_keep_is_reported_naming_the_joint(tmp_path: Path) -> None:
    _, limited = ur5_limited(tmp_path, "elbow_joint", 1.70, 1.85)
    with pytest.raises(redplan.InfeasibleError, match=r"joint 3 'elbow_joint' is outside \[1\.7, 1\.85\]"):
        redplan.plan(limited)
    _, outside = ur5_limited(tmp_path, "elbow_joint", -0.1, 0.1)
    outside_limits = r"seed.*joint 3 \('elbow_joint'\).*outside its position limits"
    with pytest.raises(redplan.ScenarioError, match=outside_limits):
        redplan.plan(outside)


def test_a_lock_that_contradicts_a_mimic_is_a_scenario_error() -> None:
    # The Panda's second finger mimics the first: a lock that contradicts the URDF is refused.
    panda = robot_file("panda_description/urdf/panda.urdf")
    with pytest.raises(
        redplan.ScenarioError,
        match=r"chain\.locked\.panda_finger_joint2: disagrees with the URDF: the joint follows the "
        r"joint 'panda_finger_joint1' by <mimic>",
    ):
        redplan.SpatialArm.from_urdf(
            panda,
            "panda_link0",
            "panda_hand_tcp",
            locked={"panda_finger_joint1": 0.03, "panda_finger_joint2": 0.01},
        )
