"""A planned UR5 motion's clearance against Pinocchio and coal.

redplan plans the UR5 weld line with a `[collision]` section and checks it with the URDF's
`<collision>` shapes (parry); here Pinocchio reads the same URDF (`buildGeomFromUrdf`), the
obstacle is added as a coal box and `computeDistances` measures every pair redplan checks at
every sample of the plan: the smallest is at least the clearance and agrees with the
certificate's.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

import redplan

pin: Any = pytest.importorskip("pinocchio")
coal: Any = pytest.importorskip("coal")

ROOT = Path(__file__).resolve().parents[3]
URDF = ROOT / "models" / "ur5.urdf"
BLOCK = {"name": "block", "position": [0.45, 0.0, 0.0], "size": [0.1, 0.1, 0.1]}
CLEARANCE = 0.01


def scenario(tmp_path: Path) -> redplan.Scenario:
    text = (ROOT / "examples" / "scenarios" / "ur5-weld-line.toml").read_text()
    text += (
        f"\n[collision]\nclearance = {CLEARANCE}\n\n[[collision.obstacles]]\n"
        f'name = "{BLOCK["name"]}"\nshape = "box"\nposition = {BLOCK["position"]}\nsize = {BLOCK["size"]}\n'
    )
    path = tmp_path / "ur5-block.toml"
    path.write_text(text)
    return redplan.Scenario.from_file(path)


def smallest_distance(joint_names: list[str], samples: np.ndarray) -> float:
    """coal's smallest distance over the samples: every robot shape to the block, and every two
    shapes on bodies that are not parent and child (the base included)."""
    model = pin.buildModelFromUrdf(str(URDF))
    geom = pin.buildGeomFromUrdf(model, str(URDF), pin.GeometryType.COLLISION)
    body_of = []
    for g in geom.geometryObjects:
        name = model.names[g.parentJoint]
        body_of.append(0 if g.parentJoint == 0 else joint_names.index(name) + 1)
    robots = len(body_of)
    pose = pin.SE3(np.eye(3), np.array(BLOCK["position"], dtype=float))
    geom.addGeometryObject(pin.GeometryObject(BLOCK["name"], 0, pose, coal.Box(*BLOCK["size"])))
    for i in range(robots):
        geom.addCollisionPair(pin.CollisionPair(i, robots))
        for j in range(i + 1, robots):
            a, b = sorted((body_of[i], body_of[j]))
            if b >= a + 2:
                geom.addCollisionPair(pin.CollisionPair(i, j))
    data = model.createData()
    gdata = pin.GeometryData(geom)
    smallest = np.inf
    for q in samples:
        qfull = pin.neutral(model)
        for k, name in enumerate(joint_names):
            qfull[model.joints[model.getJointId(name)].idx_q] = q[k]
        pin.computeDistances(model, data, geom, gdata, qfull)
        smallest = min(smallest, min(max(r.min_distance, 0.0) for r in gdata.distanceResults))
    return float(smallest)


def test_a_planned_ur5_keeps_the_clearance_coal_measures(tmp_path: Path) -> None:
    plan = redplan.plan(scenario(tmp_path), "fixed")
    cert: Any = plan.certificate
    assert cert["ok"], cert["failures"]
    arm = redplan.SpatialArm.from_urdf(URDF, "base_link", "tool0")
    theirs = smallest_distance(arm.joint_names, np.asarray(plan.q))
    assert theirs >= CLEARANCE
    assert cert["proven_clearance"] >= CLEARANCE
    # The certificate's smallest distance is measured at the samples (and, where its proof
    # looked closer, between them): never above coal's, and close to it.
    assert cert["min_clearance"] <= theirs + 1e-9
    assert abs(cert["min_clearance"] - theirs) <= 1e-5, (cert["min_clearance"], theirs)
