"""``redplan.map`` gives the same rows and the same CSV as ``redplan map``."""

from __future__ import annotations

import csv
import subprocess
from pathlib import Path

import pytest

import redplan

# Around the default 5 mm circle; the x = 0.4 m column is out of the 0.4 m arm's reach.
X = (0.2, 0.4, 3)
Y = (-0.05, 0.05, 3)


def light() -> redplan.Scenario:
    """The default scenario with a coarse fixed-orientation search, to keep the map quick."""
    return redplan.Scenario.default().with_settings("fixed", eta_count=72, samples=200)


def axis(spec: tuple[float, float, int]) -> str:
    return f"{spec[0]!r}:{spec[1]!r}:{spec[2]}"


def cli_map(binary: Path, scenario: redplan.Scenario, out: Path) -> str:
    scenario_file = out.parent / "scenario.toml"
    scenario.save(scenario_file)
    args = [str(binary), "map", str(scenario_file), "--planner", "fixed", "--out-dir", str(out)]
    args += [f"--x={axis(X)}", f"--y={axis(Y)}", "-q"]
    result = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    return (out / "map.csv").read_text()


def test_the_map_equals_the_cli_map(redplan_bin: Path, tmp_path: Path) -> None:
    scenario = light()
    cli_csv = cli_map(redplan_bin, scenario, tmp_path / "cli")
    ours_csv = tmp_path / "ours.csv"
    result = redplan.map(scenario, X, Y, planner="fixed", csv=ours_csv)
    assert ours_csv.read_text() == cli_csv
    assert result["resumed"] == 0

    data = [line for line in cli_csv.splitlines() if not line.startswith("#")]
    cli_rows = list(csv.DictReader(data))
    rows = result["rows"]
    assert len(rows) == len(cli_rows) == 9
    for row, theirs in zip(rows, cli_rows):
        assert (row["ix"], row["iy"], row["k"]) == (int(theirs["ix"]), int(theirs["iy"]), int(theirs["k"]))
        assert (row["x"], row["y"], row["angle"]) == (
            float(theirs["x_m"]),
            float(theirs["y_m"]),
            float(theirs["angle_rad"]),
        )
        assert row["status"] == theirs["status"]
        if row["status"] == "certified":
            assert row["speed"] == float(theirs["speed_m_s"])
            assert row["elbow"] == theirs["elbow"]
            assert row["reason"] is None
        else:
            assert row["speed"] is None and row["elbow"] is None
            assert row["reason"] == theirs["reason"]
    assert [r["status"] for r in rows if r["ix"] == 2] == ["unreachable"] * 3
    assert all(r["status"] == "certified" for r in rows if r["ix"] < 2)
    best = result["best"]
    assert best is not None
    assert best["speed"] == max(r["speed"] or 0.0 for r in rows)
    assert best == next(r for r in rows if r["speed"] == best["speed"])

    # Without a CSV, and on one thread: the same rows.
    assert redplan.map(scenario, X, Y, planner="fixed", workers=1)["rows"] == rows


def test_an_interrupted_csv_is_continued_and_another_maps_is_refused(tmp_path: Path) -> None:
    scenario = light()
    file = tmp_path / "map.csv"
    full = redplan.map(scenario, X, Y, planner="fixed", csv=file)
    text = file.read_text()
    # The header, four rows and part of the fifth.
    lines = text.splitlines(keepends=True)
    header = sum(1 for line in lines if line.startswith("#")) + 1
    file.write_text("".join(lines[: header + 4]) + lines[header + 4][:8])
    resumed = redplan.map(scenario, X, Y, planner="fixed", csv=file)
    assert resumed["resumed"] == 4
    assert resumed["rows"] == full["rows"]
    assert file.read_text() == text

    with pytest.raises(redplan.ScenarioError, match="a map of rotations = 1, not 2"):
        redplan.map(scenario, X, Y, rotations=2, planner="fixed", csv=file)
    with pytest.raises(redplan.ScenarioError, match="the fixed planner, not pinv"):
        redplan.map(scenario, X, Y, planner="pinv", csv=file)
    assert file.read_text() == text


def fnv1a64(data: bytes) -> int:
    """64-bit FNV-1a, the map CSV's row fingerprint, to forge a row as a careful editor could."""
    h = 0xCBF29CE484222325
    for byte in data:
        h = ((h ^ byte) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def test_a_resumed_csv_refuses_edited_rows_and_a_forged_fastest_row(tmp_path: Path) -> None:
    scenario = light()
    file = tmp_path / "map.csv"
    full = redplan.map(scenario, X, Y, planner="fixed", csv=file)
    text = file.read_text()
    lines = text.splitlines(keepends=True)
    header_lines = sum(1 for line in lines if line.startswith("#")) + 1
    header = "".join(lines[:header_lines])
    best = full["best"]
    assert best is not None
    k = next(
        i
        for i, line in enumerate(lines[header_lines:], start=header_lines)
        if line.startswith(f"{best['ix']},{best['iy']},{best['k']},")
    )
    fields = lines[k].rstrip("\n").split(",")

    def refused(line: str) -> str:
        """The message of a resumed map whose fastest row is `line`; the file stays as it is."""
        edited = "".join(lines[:k]) + line + "\n" + "".join(lines[k + 1 :])
        file.write_text(edited)
        with pytest.raises(redplan.ScenarioError) as error:
            redplan.map(scenario, X, Y, planner="fixed", csv=file)
        assert file.read_text() == edited
        return str(error.value)

    # Edited by hand: the row no longer matches its fingerprint.
    message = refused(",".join(fields[:7] + ["99"] + fields[8:]))
    assert f"map.csv: line {k + 1}: the row of placement ({best['ix']}, {best['iy']}, {best['k']})" in message
    assert "does not match its row_fnv1a64" in message

    # Forged with a matching fingerprint: the fastest row is planned again, and refused.
    body = ",".join(fields[:7] + ["99"] + fields[8:10])
    message = refused(f"{body},{fnv1a64((header + body).encode()):016x}")
    assert f"line {k + 1}: its certified speed 99 m/s" in message
    assert "is not what planning the placement again gives" in message

    # Untouched, it resumes to the same rows and bytes.
    file.write_text(text)
    assert redplan.map(scenario, X, Y, planner="fixed", csv=file)["rows"] == full["rows"]
    assert file.read_text() == text


def test_a_spatial_scenario_raises_naming_its_arm(tmp_path: Path) -> None:
    file = tmp_path / "map.csv"
    with pytest.raises(redplan.ScenarioError) as error:
        redplan.map(redplan.Scenario.example("ur5-weld-line"), X, Y, planner="fixed", csv=file)
    assert error.value.field == "arm.urdf"
    assert "maps of spatial (URDF) arms are not supported" in str(error.value)
    assert not file.exists()


@pytest.mark.parametrize(
    ("grid", "words"),
    [
        ({"x": (0.2, 0.1, 3)}, "x: MIN = 0.2 must be below MAX = 0.1"),
        ({"y": (0.0, 0.1, 0)}, "y: N must be at least 1"),
        ({"y": (0.0, 0.1, -2)}, "y: N must be at least 1"),
        ({"x": (float("nan"), 0.1, 3)}, "x: MIN = NaN must be a finite number"),
        ({"x": (0.0, 0.1, 1001)}, "cap of 1000 points per axis"),
        ({"rotations": 0}, "rotations: K must be at least 1"),
        ({"rotations": 361}, "cap of 360 rotations"),
        ({"x": (0.0, 1.0, 1000), "y": (0.0, 1.0, 1000), "rotations": 2}, "at most 1000000 placements"),
        ({"planner": "bogus"}, "planner"),
        ({"workers": 0}, "workers"),
    ],
)
def test_bad_grids_raise_scenario_errors(grid: dict[str, object], words: str) -> None:
    args: dict[str, object] = {"x": X, "y": Y, "rotations": 1, "planner": "fixed", **grid}
    with pytest.raises(redplan.ScenarioError) as error:
        redplan.map(light(), **args)  # type: ignore[arg-type]
    assert words in str(error.value)
