"""Bad input raises ScenarioError naming the field; no motion raises InfeasibleError."""

from __future__ import annotations

import math
import pickle
from typing import Any, Callable

import pytest

import redplan


def default_dict() -> dict[str, Any]:
    return redplan.Scenario.default().to_dict()


def with_change(change: Callable[[dict[str, Any]], None]) -> dict[str, Any]:
    data = default_dict()
    change(data)
    return data


def test_exception_tree() -> None:
    assert issubclass(redplan.ScenarioError, redplan.RedplanError)
    assert issubclass(redplan.ScenarioError, ValueError)
    assert issubclass(redplan.InfeasibleError, redplan.RedplanError)
    assert not issubclass(redplan.InfeasibleError, ValueError)
    assert redplan.ScenarioError.__module__ == "redplan"


@pytest.mark.parametrize(
    ("change", "field", "reason"),
    [
        (
            lambda d: d["arm"]["links"][0].update(mass=-0.2),
            "arm.links[0].mass",
            "greater than 0",
        ),
        (
            lambda d: d["arm"]["links"][1].update(inertia=math.nan),
            "arm.links[1].inertia",
            "finite",
        ),
        (
            lambda d: d["arm"]["links"][2].update(torque_min=0.2, torque_max=0.1),
            "arm.links[2].torque_min",
            "below 0",
        ),
        (
            lambda d: d["arm"]["links"][0].update(torque_max=-6.4),
            "arm.links[0].torque_max",
            "above 0",
        ),
        (
            lambda d: d["planner"]["paper"].update(rv_range=[5.0, -5.0]),
            "planner.paper.rv_range",
            "below the second",
        ),
        (
            lambda d: d["arm"]["links"][0].update(massx=1.0),
            "arm.links",
            "unknown field `massx`",
        ),
        (lambda d: d.update(colour="red"), "scenario", "unknown field `colour`"),
        (
            lambda d: d["arm"]["links"][0].update(mass="heavy"),
            "arm.links.mass",
            "invalid type",
        ),
        (
            lambda d: d["path"].update(center=[1.0, 0.0]),
            "path",
            "out of the arm's reach",
        ),
        (lambda d: d["path"].update(radius=-0.01), "path.radius", "greater than 0"),
        (lambda d: d["arm"].update(gravity=math.inf), "arm.gravity", "finite"),
        (
            lambda d: d["planner"]["baseline"].update(samples=1),
            "planner.baseline.samples",
            "at least 2",
        ),
    ],
)
def test_bad_dict_names_the_field(
    change: Callable[[dict[str, Any]], None], field: str, reason: str
) -> None:
    with pytest.raises(redplan.ScenarioError) as caught:
        redplan.Scenario.from_dict(with_change(change))
    message = str(caught.value)
    assert message.startswith(field), message
    assert reason in message, message


def test_scenario_error_carries_field_value_and_reason() -> None:
    data = with_change(lambda d: d["arm"]["links"][1].update(mass=-0.06))
    with pytest.raises(redplan.ScenarioError) as caught:
        redplan.Scenario.from_dict(data)
    error = caught.value
    assert error.field == "arm.links[1].mass"
    assert error.value == "-0.06"
    assert error.reason == "must be greater than 0"
    assert str(error) == "arm.links[1].mass: must be greater than 0 (got -0.06)"
    # The attributes survive a pickle (a Dask worker's error reaches the client).
    back = pickle.loads(pickle.dumps(error))
    assert (back.field, back.value, back.reason) == (error.field, error.value, error.reason)


def test_a_parse_error_names_the_dotted_field_and_the_parser_message() -> None:
    data = with_change(lambda d: d["arm"]["links"][0].update(mass="heavy"))
    with pytest.raises(redplan.ScenarioError) as caught:
        redplan.Scenario.from_dict(data)
    error = caught.value
    assert error.field == "arm.links.mass"
    assert error.value is None
    assert error.reason is not None and error.reason.startswith("invalid type")


def test_errors_found_in_python_name_the_field_too() -> None:
    scenario = redplan.Scenario.default()
    with pytest.raises(redplan.ScenarioError) as caught:
        redplan.bound(scenario, eta_cells=-3)
    assert (caught.value.field, caught.value.value) == ("eta_cells", "-3")
    with pytest.raises(redplan.ScenarioError) as caught:
        scenario.set_torque_limits([6.4, "strong", 0.1])  # type: ignore[list-item]
    assert (caught.value.field, caught.value.value) == ("arm.links[1]", "'strong'")
    assert caught.value.reason == "a torque limit is a number or a (torque_min, torque_max) pair"
    with pytest.raises(redplan.ScenarioError) as caught:
        redplan.plan(scenario, "paper", step_size=1e-3)
    assert caught.value.field == "planner.paper.step_size"
    assert caught.value.reason is not None and caught.value.reason.startswith("unknown setting")


def test_an_error_without_a_field_leaves_it_none() -> None:
    error = redplan.ScenarioError("made by hand")
    assert (error.field, error.value, error.reason) == (None, None, None)
    with pytest.raises(redplan.ScenarioError) as caught:
        redplan.Plan.from_json_string("{")
    assert caught.value.field == "<string>"
    assert caught.value.value is None and caught.value.reason


def test_a_sweep_error_names_the_scenario_in_the_field() -> None:
    good = redplan.Scenario.default()
    with pytest.raises(redplan.ScenarioError) as caught:
        redplan.sweep([good, good], "paper", periodic=True)
    # The paper planner cannot loop: a request it does not support, of no one field.
    assert caught.value.field == "scenarios[0]"
    assert caught.value.reason is not None
    assert caught.value.reason.startswith("planner.periodic with the paper planner")
    assert str(caught.value).startswith("scenarios[0]: unsupported: planner.periodic")


def test_bad_toml_names_the_field() -> None:
    text = redplan.Scenario.default().to_toml().replace("mass = 0.2", "mass = -0.2", 1)
    with pytest.raises(redplan.ScenarioError, match=r"arm\.links\[0\]\.mass"):
        redplan.Scenario.from_toml(text)


def test_missing_file_is_file_not_found(tmp_path: Any) -> None:
    with pytest.raises(FileNotFoundError, match="nowhere.toml"):
        redplan.Scenario.from_file(tmp_path / "nowhere.toml")


def test_refused_edit_leaves_the_scenario_unchanged() -> None:
    scenario = redplan.Scenario.default()
    before = scenario.to_dict()
    with pytest.raises(redplan.ScenarioError, match=r"arm\.links\[1\]\.torque_min"):
        scenario.set_torque_limits([6.4, (3.0, 2.7), 0.1])
    with pytest.raises(redplan.ScenarioError, match="one limit per joint"):
        scenario.set_torque_limits([1.0, 2.0])
    with pytest.raises(redplan.ScenarioError, match=r"arm\.links\[0\]\.com"):
        scenario.set_link(0, com=0.5)
    with pytest.raises(redplan.ScenarioError, match="out of the arm's reach"):
        scenario.path = {"kind": "line", "start": [0.25, 0.0], "end": [0.6, 0.0]}
    with pytest.raises(redplan.ScenarioError, match=r"arm\.gravity"):
        scenario.update({"arm": {"gravity": -9.81}})
    assert scenario.to_dict() == before


def test_unknown_planner_and_setting() -> None:
    scenario = redplan.Scenario.default()
    with pytest.raises(redplan.ScenarioError, match="planner.*must be one of"):
        redplan.plan(scenario, "fastest")  # type: ignore[arg-type]
    with pytest.raises(redplan.ScenarioError, match=r"planner\.paper\.step_size: unknown setting"):
        redplan.plan(scenario, "paper", step_size=1e-3)
    with pytest.raises(redplan.ScenarioError, match=r"planner\.baseline\.dt: unknown setting"):
        redplan.plan(scenario, "pinv", dt=1e-3)
    with pytest.raises(redplan.ScenarioError, match=r"planner\.paper\.dt"):
        redplan.plan(scenario, "paper", dt=-1.0)
    with pytest.raises(redplan.ScenarioError, match=r"speed"):
        redplan.plan(scenario, "pinv", speed=-1.0)


def test_a_periodic_motion_is_refused_by_planners_that_cannot_loop() -> None:
    scenario = redplan.Scenario.default()
    for planner in ("paper", "pinv"):
        with pytest.raises(redplan.ScenarioError, match=r"planner\.periodic with the " + planner):
            redplan.plan(scenario, planner, periodic=True)


def test_prohibited_area_input_is_checked(default_scenario: redplan.Scenario) -> None:
    with pytest.raises(redplan.ScenarioError, match=r"^s: must lie on the path"):
        redplan.prohibited_area(default_scenario, 1.0, 0.5, [0.0], [0.0])
    with pytest.raises(redplan.ScenarioError, match=r"^elbow"):
        redplan.prohibited_area(default_scenario, 0.0, 0.5, [0.0], [0.0], elbow="up")  # type: ignore[arg-type]
    with pytest.raises(redplan.ScenarioError, match=r"^eta: every value must be a finite"):
        redplan.prohibited_area(default_scenario, 0.0, 0.5, [math.nan], [0.0])
    with pytest.raises(redplan.ScenarioError, match=r"^rv: must not be empty"):
        redplan.prohibited_area(default_scenario, 0.0, 0.5, [0.0], [])


def infeasible_scenario() -> redplan.Scenario:
    """A vertical arm too weak to hold itself up: no speed, however slow, keeps the limits."""
    scenario = redplan.Scenario.default()
    scenario.update({"arm": {"gravity": 9.81}})
    scenario.set_torque_limits([0.01, 0.01, 0.001])
    return scenario


@pytest.mark.parametrize("planner", ["pinv", "fixed"])
def test_too_weak_an_arm_is_infeasible(planner: str) -> None:
    with pytest.raises(redplan.InfeasibleError, match="no motion found"):
        redplan.plan(infeasible_scenario(), planner)  # type: ignore[arg-type]


def test_infeasible_speed_raises_and_the_verdict_keeps_the_motion(
    pinv_plan: redplan.Plan,
) -> None:
    scenario = redplan.Scenario.default()
    speed = 1.5 * pinv_plan.speed
    with pytest.raises(redplan.InfeasibleError, match="joint"):
        redplan.plan(scenario, "pinv", speed=speed)
    verdict = redplan.evaluate(scenario, "pinv", speed)
    assert not verdict.feasible
    assert verdict.plan is None
    failure = verdict.failure
    assert failure is not None and failure["ratio"] > 1.0
    motion = verdict.motion
    assert motion is not None and not motion.feasible
    assert motion.speed == speed
    # The motion is the pseudo-inverse profile run faster: torques beyond the limits.
    assert max(motion.certificate["max_torque_ratio"]) == pytest.approx(failure["ratio"])
    assert motion.torque_ratio.max() > 1.0
