"""The cell examples as a controller would run them, checked by libraries that share no code with
redplan: the ROS 2 trajectory exported at 500 Hz is replayed through Pinocchio (inverse dynamics,
forward kinematics, the hand's velocity) and coal (distances to the obstacles): the exported
efforts are Pinocchio's RNEA of the exported state and within the torque limits, the joints within
their position limits, every link at least the clearance from every obstacle, the hand at the
constant seam speed over the seam's interval, and the arm at rest at both ends."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin
import pytest

import redplan

PERIOD = 0.002
ROOT = Path(__file__).resolve().parents[3]


def planar_model(scenario: dict[str, Any]) -> tuple[pin.Model, int]:
    """The planar arm as a Pinocchio chain of revolute z joints, and its hand frame's id."""
    model = pin.Model()
    model.gravity.linear = np.array([0.0, -scenario["arm"]["gravity"], 0.0])
    parent, placement = 0, pin.SE3.Identity()
    for i, link in enumerate(scenario["arm"]["links"]):
        joint = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        inertia = np.diag([0.0, 0.0, link["inertia"]])
        model.appendBodyToJoint(
            joint, pin.Inertia(link["mass"], np.array([link["com"], 0.0, 0.0]), inertia), pin.SE3.Identity()
        )
        parent, placement = joint, pin.SE3(np.eye(3), np.array([link["length"], 0.0, 0.0]))
    hand = model.addFrame(pin.Frame("hand", parent, placement, pin.FrameType.OP_FRAME))
    return model, hand


def exported_points(plan: redplan.Plan) -> tuple[np.ndarray, ...]:
    message = json.loads(plan.export("ros2-json", PERIOD) or "")
    points = message["points"]
    t = np.array([p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"] for p in points])
    keys = ("positions", "velocities", "accelerations", "effort")
    columns = [np.array([p[key] for p in points]) for key in keys]
    return (t, *columns)


def capsule_between(a: np.ndarray, b: np.ndarray, radius: float) -> coal.CollisionObject:
    """A coal capsule around the segment a-b (coal's capsule lies along its local z)."""
    axis = b - a
    length = float(np.linalg.norm(axis))
    z = axis / length
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    rotation = np.column_stack([x, np.cross(z, x), z])
    return coal.CollisionObject(coal.Capsule(radius, length), rotation, (a + b) / 2.0)


def planar_obstacle(o: dict[str, Any]) -> coal.CollisionObject:
    """A planar obstacle as a tall coal solid through the arm's plane (circles only here)."""
    assert o["shape"] == "circle", o
    x, y = o["position"]
    return coal.CollisionObject(coal.Cylinder(o["radius"], 10.0), np.eye(3), np.array([x, y, 0.0]))


def distance(a: coal.CollisionObject, b: coal.CollisionObject) -> float:
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    return float(coal.distance(a, b, request, result))


@pytest.mark.parametrize("example", ["paper-cell"])
def test_the_exported_500_hz_trajectory_keeps_every_limit_pinocchio_and_coal_compute(example: str) -> None:
    scenario = redplan.Scenario.example(example)
    spec = scenario.to_dict()
    plan = redplan.plan(scenario)
    assert plan.feasible and plan.run is not None
    t, q, qd, qdd, effort = exported_points(plan)
    model, hand = planar_model(spec)
    data = model.createData()
    links = spec["arm"]["links"]
    collision = spec["collision"]
    obstacles = [planar_obstacle(o) for o in collision["obstacles"]]
    t0, t1 = plan.run["seam_interval"]
    seam_speeds = []
    tolerance = spec["planner"]["certificate"]["tolerance"]
    for k in range(len(t)):
        tau = pin.rnea(model, data, q[k], qd[k], qdd[k])
        limit = np.array([max(abs(link["torque_min"]), abs(link["torque_max"])) for link in links])
        np.testing.assert_allclose(effort[k], tau, atol=1e-9 * limit.max())
        for i, link in enumerate(links):
            low, high = link["torque_min"], link["torque_max"]
            assert low * (1 + tolerance) <= tau[i] <= high * (1 + tolerance), (k, i)
            lo, hi = link.get("position_min", -np.inf), link.get("position_max", np.inf)
            assert lo - 1e-9 <= q[k][i] <= hi + 1e-9, (k, i)
        pin.forwardKinematics(model, data, q[k], qd[k])
        pin.updateFramePlacements(model, data)
        joints = [data.oMi[j].translation for j in range(1, model.njoints)] + [data.oMf[hand].translation]
        for i in range(len(links)):
            link = capsule_between(np.array(joints[i]), np.array(joints[i + 1]), collision["link_radius"])
            for obstacle in obstacles:
                assert distance(link, obstacle) >= collision["clearance"] - 1e-9, (k, i)
        if t0 <= t[k] <= t1:
            velocity = pin.getFrameVelocity(model, data, hand, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            seam_speeds.append(np.linalg.norm(velocity.linear))
    # Rest at both ends; the constant speed over the seam at the exported instants inside it.
    assert np.all(qd[0] == 0.0) and np.all(qd[-1] == 0.0)
    assert len(seam_speeds) >= 5
    np.testing.assert_allclose(seam_speeds, plan.speed, rtol=1e-6)


def spatial_model(arm: dict[str, Any]) -> tuple[pin.Model, int, np.ndarray]:
    """Pinocchio's own reading of the URDF (mimic joints followed), the payload joined to the body
    carrying the tool, the tool point's frame id, and the neutral configuration with the locked
    joints at their values."""
    urdf = str(ROOT / "models" / f"{arm['model']}.urdf")
    model = pin.buildModelFromUrdf(urdf, mimic=True)
    tool = model.frames[model.getFrameId(arm["tool_link"])]
    offset = np.array(arm.get("tool_offset", {}).get("xyz", [0.0, 0.0, 0.0]), dtype=float)
    assert not any(arm.get("tool_offset", {}).get("rpy", [])), "a rotated tool offset is not read here"
    tcp_placement = tool.placement * pin.SE3(np.eye(3), offset)
    tcp = model.addFrame(pin.Frame("tcp", tool.parentJoint, tcp_placement, pin.FrameType.OP_FRAME))
    if payload := arm.get("payload"):
        i = payload.get("inertia", {})
        tensor = np.array(
            [
                [i.get("ixx", 0.0), i.get("ixy", 0.0), i.get("ixz", 0.0)],
                [i.get("ixy", 0.0), i.get("iyy", 0.0), i.get("iyz", 0.0)],
                [i.get("ixz", 0.0), i.get("iyz", 0.0), i.get("izz", 0.0)],
            ]
        )
        com = np.array(payload.get("com", [0.0, 0.0, 0.0]), dtype=float)
        body = pin.Inertia(payload["mass"], com, tensor)
        model.appendBodyToJoint(tool.parentJoint, body, tcp_placement)
    neutral = pin.neutral(model)
    for name, value in arm.get("locked", {}).items():
        neutral[model.joints[model.getJointId(name)].idx_q] = value
    return model, tcp, neutral


def spatial_checks(plan: redplan.Plan, spec: dict[str, Any]) -> list[float]:
    """The exported trajectory of a URDF arm against Pinocchio (RNEA, limits, the tool point's
    speed) and coal (every URDF collision shape to every obstacle); the seam's speeds at its
    instants."""
    arm = spec["arm"]["urdf"]
    model, tcp, neutral = spatial_model(arm)
    urdf = str(ROOT / "models" / f"{arm['model']}.urdf")
    geom = pin.buildGeomFromUrdf(model, urdf, pin.GeometryType.COLLISION)
    robots = len(geom.geometryObjects)
    collision = spec["collision"]
    for o in collision["obstacles"]:
        if o["shape"] == "plane":
            normal = np.array(o["normal"], dtype=float)
            shape = coal.Halfspace(normal, float(normal @ np.array(o["position"], dtype=float)))
            pose = pin.SE3.Identity()
        else:
            assert o["shape"] == "box" and "rpy" not in o, o
            shape = coal.Box(*o["size"])
            pose = pin.SE3(np.eye(3), np.array(o["position"], dtype=float))
        geom.addGeometryObject(pin.GeometryObject(o["name"], 0, pose, shape))
    for i in range(robots):
        for j in range(robots, len(geom.geometryObjects)):
            geom.addCollisionPair(pin.CollisionPair(i, j))
    data, gdata = model.createData(), pin.GeometryData(geom)
    names = plan.joint_names
    index_q = [model.joints[model.getJointId(n)].idx_q for n in names]
    index_v = [model.joints[model.getJointId(n)].idx_v for n in names]
    t, q, qd, qdd, effort = exported_points(plan)
    t0, t1 = plan.run["seam_interval"]
    tolerance = spec["planner"]["certificate"]["tolerance"]
    speeds = []
    for k in range(len(t)):
        full = [neutral.copy(), np.zeros(model.nv), np.zeros(model.nv)]
        for col, index, values in zip(full, (index_q, index_v, index_v), (q[k], qd[k], qdd[k])):
            col[index] = values
        tau = pin.rnea(model, data, *full)[index_v]
        limit = model.effortLimit[index_v]
        np.testing.assert_allclose(effort[k], tau, atol=1e-9 * limit.max())
        assert np.all(np.abs(tau) <= limit * (1 + tolerance)), k
        lower, upper = model.lowerPositionLimit[index_q], model.upperPositionLimit[index_q]
        assert np.all(q[k] >= lower - 1e-9) and np.all(q[k] <= upper + 1e-9), k
        pin.computeDistances(model, data, geom, gdata, full[0])
        nearest = min(r.min_distance for r in gdata.distanceResults)
        assert nearest >= collision["clearance"] - 1e-9, (k, nearest)
        if t0 <= t[k] <= t1:
            pin.forwardKinematics(model, data, full[0], full[1])
            velocity = pin.getFrameVelocity(model, data, tcp, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            speeds.append(float(np.linalg.norm(velocity.linear)))
    assert np.all(qd[0] == 0.0) and np.all(qd[-1] == 0.0)
    return speeds


@pytest.mark.parametrize("example", ["ur5-weld-cell", "panda-dispense-cell"])
def test_a_urdf_cell_s_500_hz_export_keeps_every_limit_pinocchio_and_coal_compute(example: str) -> None:
    scenario = redplan.Scenario.example(example)
    plan = redplan.plan(scenario, "fixed")
    assert plan.feasible and plan.run is not None
    speeds = spatial_checks(plan, scenario.to_dict())
    assert len(speeds) >= 50
    np.testing.assert_allclose(speeds, plan.speed, rtol=1e-6)


def test_the_ur5_weld_cell_from_home_and_back_keeps_every_limit_pinocchio_and_coal_compute() -> None:
    home = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0]
    scenario = redplan.Scenario.example("ur5-weld-cell")
    scenario.update({"run": {"ends": "rest", "start": home, "end": home}})
    plan = redplan.plan(scenario, "fixed")
    assert plan.feasible and plan.run is not None
    assert plan.run["transfer_in"][0] == 0.0
    assert plan.run["transfer_out"][1] == plan.run["duration"]
    speeds = spatial_checks(plan, scenario.to_dict())
    assert len(speeds) >= 50
    np.testing.assert_allclose(speeds, plan.speed, rtol=1e-6)
    # The export starts at home and ends there, at rest (spatial_checks asserts the rest).
    _, q, _, _, _ = exported_points(plan)
    np.testing.assert_allclose(q[0], home, atol=1e-12)
    np.testing.assert_allclose(q[-1], home, atol=1e-12)
