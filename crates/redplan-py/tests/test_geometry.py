"""The spatial arms' collision distances against Pinocchio and coal.

Pinocchio reads the same URDF's `<collision>` elements (`buildGeomFromUrdf`) and coal measures
the distances (`computeDistances`); redplan measures them with parry. Both at random
configurations within the joint limits: link to obstacle (a box and a sphere in the world) and
link to link for the pairs redplan checks (not parent and child). Spheres and boxes are exact in
both libraries; cylinders go through GJK in both (redplan keeps the separation the shapes'
support functions prove, never above the true distance), on the shipped models.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

import redplan

pin: Any = pytest.importorskip("pinocchio")
coal: Any = pytest.importorskip("coal")

MODELS = Path(__file__).resolve().parents[3] / "models"

OBSTACLES = [
    {
        "name": "block",
        "shape": "box",
        "position": [0.45, 0.1, 0.2],
        "rpy": [0.1, -0.2, 0.3],
        "size": [0.2, 0.3, 0.1],
    },
    {"name": "ball", "shape": "sphere", "position": [-0.2, 0.4, 0.5], "radius": 0.08},
]

INERTIAL = (
    '<inertial><mass value="1"/>'
    '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
)


def collision(xyz: str, rpy: str, geometry: str) -> str:
    return f'<collision><origin xyz="{xyz}" rpy="{rpy}"/><geometry>{geometry}</geometry></collision>'


def joint(name: str, parent: str, child: str, xyz: str, axis: str) -> str:
    return (
        f'<joint name="{name}" type="revolute"><origin xyz="{xyz}"/><parent link="{parent}"/>'
        f'<child link="{child}"/><axis xyz="{axis}"/>'
        '<limit lower="-3" upper="3" effort="10" velocity="1"/></joint>'
    )


# Spheres and boxes only, on a 3-joint arm with a fixed child and rotated collision origins.
PRIMITIVES = "".join(
    [
        '<robot name="prims">',
        '<link name="base">' + collision("0 0 0.05", "0 0 0", '<box size="0.2 0.2 0.1"/>') + "</link>",
        '<link name="l1">'
        + INERTIAL
        + collision("0 0 0.15", "0.3 0 0", '<box size="0.08 0.1 0.3"/>')
        + "</link>",
        '<link name="l2">' + INERTIAL + collision("0.2 0 0", "0 0 0", '<sphere radius="0.05"/>') + "</link>",
        '<link name="l2_tip">' + collision("0 0 0", "0 0 0", '<sphere radius="0.04"/>') + "</link>",
        '<link name="l3">'
        + INERTIAL
        + collision("0.15 0 0", "0 0.2 0.4", '<box size="0.3 0.05 0.05"/>')
        + "</link>",
        joint("j1", "base", "l1", "0 0 0.1", "0 0 1"),
        joint("j2", "l1", "l2", "0 0 0.3", "0 1 0"),
        '<joint name="tip" type="fixed"><origin xyz="0.4 0 0"/>'
        '<parent link="l2"/><child link="l2_tip"/></joint>',
        joint("j3", "l2", "l3", "0.4 0 0", "0 1 0"),
        "</robot>",
    ]
)


def se3(position: list[float], rpy: list[float] | None = None) -> Any:
    r = pin.rpy.rpyToMatrix(*(rpy or [0.0, 0.0, 0.0]))
    return pin.SE3(r, np.array(position, dtype=float))


def reference_distances(
    path: Path, arm: redplan.SpatialArm, bodies: list[str], q: np.ndarray
) -> dict[tuple[str, str], float]:
    """Pinocchio's and coal's distance per pair of (link, obstacle or link), the smallest over
    the pair's shapes, 0 for shapes that overlap (redplan does not report penetration)."""
    model = pin.buildModelFromUrdf(str(path))
    geom = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.COLLISION)
    # The body of each geometry object: 0 the base, k the body of the arm's joint k.
    joint_names = arm.joint_names
    body_of = []
    for g in geom.geometryObjects:
        name = model.names[g.parentJoint]
        body_of.append(0 if g.parentJoint == 0 else joint_names.index(name) + 1)
    robot_objects = len(body_of)
    for o in OBSTACLES:
        shape = coal.Box(*o["size"]) if o["shape"] == "box" else coal.Sphere(o["radius"])
        geom.addGeometryObject(pin.GeometryObject(o["name"], 0, se3(o["position"], o.get("rpy")), shape))
    pairs: list[tuple[str, str]] = []
    for i in range(robot_objects):
        for k, o in enumerate(OBSTACLES):
            geom.addCollisionPair(pin.CollisionPair(i, robot_objects + k))
            pairs.append((bodies[body_of[i]], o["name"]))
        for j in range(i + 1, robot_objects):
            a, b = sorted((body_of[i], body_of[j]))
            if b >= a + 2:
                geom.addCollisionPair(pin.CollisionPair(i, j))
                pairs.append((bodies[a], bodies[b]))
    data = model.createData()
    gdata = pin.GeometryData(geom)
    qfull = pin.neutral(model)
    for k, name in enumerate(joint_names):
        qfull[model.joints[model.getJointId(name)].idx_q] = q[k]
    pin.computeDistances(model, data, geom, gdata, qfull)
    out: dict[tuple[str, str], float] = {}
    for pair, result in zip(pairs, gdata.distanceResults, strict=True):
        d = max(result.min_distance, 0.0)
        out[pair] = min(out.get(pair, np.inf), d)
    return out


def compare(path: Path, arm: redplan.SpatialArm, bodies: list[str], tol: float, samples: int = 20) -> float:
    rng = np.random.default_rng(3)
    lower = np.maximum(arm.lower_limits, -np.pi)
    upper = np.minimum(arm.upper_limits, np.pi)
    worst = 0.0
    for _ in range(samples):
        q = rng.uniform(lower, upper)
        ours = {(a, b): d for a, b, d in arm.distances(q, OBSTACLES)}
        theirs = reference_distances(path, arm, bodies, q)
        assert set(ours) == set(theirs)
        for pair, d in theirs.items():
            worst = max(worst, abs(ours[pair] - d))
            # Never above coal's (a proven separation), and close below it.
            assert d - tol <= ours[pair] <= d + 1e-9, (pair, q, ours[pair], d)
    return worst


def test_primitive_distances_match_coal_exactly(tmp_path: Path) -> None:
    path = tmp_path / "prims.urdf"
    path.write_text(PRIMITIVES)
    arm = redplan.SpatialArm.from_urdf(path, "base", "l3")
    compare(path, arm, ["base", "l1", "l2", "l3"], tol=1e-6)


@pytest.mark.parametrize(
    ("model", "base", "tool", "bodies"),
    [
        (
            "ur5",
            "base_link",
            "tool0",
            [
                "base_link",
                "shoulder_link",
                "upper_arm_link",
                "forearm_link",
                "wrist_1_link",
                "wrist_2_link",
                "wrist_3_link",
            ],
        ),
        ("panda", "panda_link0", "panda_hand_tcp", [f"panda_link{k}" for k in range(8)]),
    ],
)
def test_the_shipped_models_distances_match_coal(model: str, base: str, tool: str, bodies: list[str]) -> None:
    path = MODELS / f"{model}.urdf"
    arm = redplan.SpatialArm.from_urdf(path, base, tool)
    # GJK on cylinders: coal converges to about 1e-7 m, redplan's proof stays within 2.5e-6 m
    # below it on these samples.
    compare(path, arm, bodies, tol=5e-6)


def test_excluded_pairs_and_bad_obstacles() -> None:
    arm = redplan.SpatialArm.from_urdf(MODELS / "ur5.urdf", "base_link", "tool0")
    q = np.zeros(6)
    pairs = {(a, b) for a, b, _ in arm.distances(q)}
    assert ("wrist_1_link", "wrist_3_link") in pairs
    assert ("wrist_1_link", "wrist_2_link") not in pairs
    fewer = {(a, b) for a, b, _ in arm.distances(q, exclude=[("wrist_3_link", "wrist_1_link")])}
    assert pairs - fewer == {("wrist_1_link", "wrist_3_link")}
    # A link and an obstacle: that pair alone leaves the list.
    with_ball = {(a, b) for a, b, _ in arm.distances(q, OBSTACLES)}
    no_base_ball = {(a, b) for a, b, _ in arm.distances(q, OBSTACLES, exclude=[("ball", "base_link")])}
    assert with_ball - no_base_ball == {("base_link", "ball")}
    with pytest.raises(redplan.ScenarioError, match=r"obstacles\[0\]"):
        arm.distances(q, [{"name": "x", "shape": "sphere", "position": [0, 0, 0], "radius": float("nan")}])
