"""Bad input through the Python API: typed exceptions whose messages quote what the
caller wrote, FileNotFoundError for missing files, typed signatures in help()."""

from __future__ import annotations

import inspect
from pathlib import Path

import pytest

import redplan


def test_a_negative_link_index_is_a_scenario_error() -> None:
    scenario = redplan.Scenario.default()
    for index in (-1, 3, 2**70):
        with pytest.raises(redplan.ScenarioError, match=r"arm\.links.*out of range"):
            scenario.set_link(index, mass=0.1)


def test_a_bad_torque_pair_reports_the_values_written() -> None:
    scenario = redplan.Scenario.default()
    with pytest.raises(redplan.ScenarioError, match=r"arm\.links\[2\].*\(3\.0, -3\.0\)"):
        scenario.set_torque_limits([6.4, 2.7, (3.0, -3.0)])
    with pytest.raises(redplan.ScenarioError, match=r"arm\.links\[0\].*-1\.5"):
        scenario.set_torque_limits([-1.5, 2.7, 0.1])
    with pytest.raises(redplan.ScenarioError, match=r"arm\.links\[1\].*'abc'"):
        scenario.set_torque_limits([6.4, "abc", 0.1])
    # Nothing changed on failure.
    assert scenario.to_toml() == redplan.Scenario.default().to_toml()


def test_a_non_numeric_link_field_keeps_the_link_index() -> None:
    scenario = redplan.Scenario.default()
    with pytest.raises(redplan.ScenarioError, match=r"arm\.links\[0\]\.mass.*'abc'"):
        scenario.set_link(0, mass="abc")
    with pytest.raises(redplan.ScenarioError, match=r"arm\.links\[2\]\.length"):
        scenario.set_link(2, length=True)
    scenario.set_link(1, velocity_max=None)


def test_missing_files_raise_file_not_found(tmp_path: Path) -> None:
    missing = tmp_path / "missing.toml"
    with pytest.raises(FileNotFoundError) as info:
        redplan.Scenario.from_file(missing)
    assert str(missing) in str(info.value)
    with pytest.raises(FileNotFoundError):
        redplan.Plan.from_json(tmp_path / "missing.json")
    # A file that exists but cannot be a scenario is still bad input.
    with pytest.raises(redplan.ScenarioError, match="directory"):
        redplan.Scenario.from_file(tmp_path)


def test_settings_over_the_budget_are_refused_before_planning() -> None:
    scenario = redplan.Scenario.default()
    with pytest.raises(redplan.ScenarioError, match=r"planner\.paper\.dt"):
        redplan.plan(scenario, "paper", dt=1e-300)
    with pytest.raises(redplan.ScenarioError, match=r"planner\.budget\.max_memory_mb"):
        redplan.evaluate(scenario, "paper", 1e-6)


def test_help_shows_the_types() -> None:
    for function in (redplan.plan, redplan.evaluate):
        signature = inspect.signature(function)
        assert "scenario" in signature.parameters
        text = str(signature)
        assert "Scenario" in text and "float" in text, text
        assert function.__doc__ and "speed" in function.__doc__


def _panda_toml(eta_joint: str) -> str:
    text = redplan.Scenario.example("panda-circle").to_toml()
    assert "eta_joint = 7" in text
    return text.replace("eta_joint = 7", f"eta_joint = {eta_joint}")


def test_eta_joint_counts_from_one_and_its_errors_name_the_field() -> None:
    for bad in ("0", "8"):
        with pytest.raises(redplan.ScenarioError, match=r"task\.eta_joint.*1 to 7") as info:
            redplan.Scenario.from_toml(_panda_toml(bad))
        assert info.value.field == "task.eta_joint"
    for bad in ("-1", "2.5"):
        with pytest.raises(redplan.ScenarioError, match=r"task\.eta_joint.*whole joint number"):
            redplan.Scenario.from_toml(_panda_toml(bad))


def test_a_negative_torque_max_is_named_as_torque_max() -> None:
    data = redplan.Scenario.default().to_dict()
    data["arm"]["links"][0]["torque_max"] = -6.4
    with pytest.raises(redplan.ScenarioError, match="above 0") as info:
        redplan.Scenario.from_dict(data)
    assert info.value.field == "arm.links[0].torque_max"


def test_a_missing_urdf_file_names_arm_urdf_file(tmp_path: Path) -> None:
    text = redplan.Scenario.example("ur5-weld-line").to_toml()
    assert 'model = "ur5"' in text
    scenario = tmp_path / "weld.toml"
    scenario.write_text(text.replace('model = "ur5"', 'file = "no-such-dir/ur5.urdf"'))
    with pytest.raises(redplan.ScenarioError, match="cannot be read") as info:
        redplan.Scenario.from_file(scenario)
    assert info.value.field == "arm.urdf.file"
    assert info.value.value == str(tmp_path / "no-such-dir" / "ur5.urdf")


def test_spatial_seams_have_the_planar_minimum_size_and_the_arm_s_reach() -> None:
    for radius, reason in ((1e-300, "too small to plan"), (30.0, "out of the arm's reach")):
        data = redplan.Scenario.example("ur5-torch-circle").to_dict()
        data["path"]["seam"]["radius"] = radius
        with pytest.raises(redplan.ScenarioError, match=reason) as info:
            redplan.Scenario.from_dict(data)
        assert str(info.value.field).startswith("path.seam")
