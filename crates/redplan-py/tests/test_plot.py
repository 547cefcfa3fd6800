"""The figures render to PNG without a display."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import redplan

matplotlib = pytest.importorskip("matplotlib")
plot = pytest.importorskip("redplan.plot")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def is_png(path: Path) -> bool:
    return path.is_file() and path.stat().st_size > 1000 and path.read_bytes()[:8] == PNG_MAGIC


@pytest.fixture(autouse=True)
def no_display(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)


def test_each_figure_renders(tmp_path: Path, fixed_plan: redplan.Plan) -> None:
    figures = {
        "c.png": plot.configuration_space(fixed_plan, s_count=12, eta_count=31, rv_count=21),
        "r.png": plot.redundancy_acceleration(fixed_plan),
        "s.png": plot.stroboscope(fixed_plan, frames=8),
        "t.png": plot.joint_torques(fixed_plan),
    }
    for name, fig in figures.items():
        assert isinstance(fig, matplotlib.figure.Figure)
        fig.savefig(tmp_path / name)
        assert is_png(tmp_path / name), name


def test_file_argument_saves(tmp_path: Path, pinv_plan: redplan.Plan) -> None:
    target = tmp_path / "torques.png"
    plot.joint_torques(pinv_plan, compare=pinv_plan, file=target)
    assert is_png(target)


def test_paper_figures_with_the_infeasible_pinv_motion(
    tmp_path: Path, fixed_plan: redplan.Plan, default_scenario: redplan.Scenario
) -> None:
    # The pseudo-inverse motion at a speed it cannot keep: drawn all the same (Fig. 8).
    faster = redplan.evaluate(default_scenario, "pinv", 1.2 * fixed_plan.speed).motion
    assert faster is not None and not faster.feasible
    files = plot.paper_figures(fixed_plan, tmp_path / "figs", compare=faster, prefix="x_")
    assert set(files) == {
        "configuration_space",
        "redundancy_acceleration",
        "stroboscope",
        "joint_torques",
        "engine_torques",
        "compared_torques",
        "compared_stroboscope",
    }
    for path in files.values():
        assert path.name.startswith("x_")
        assert is_png(path), path
    assert os.environ.get("DISPLAY") is None


def test_engine_torques_renders(tmp_path: Path, fixed_plan: redplan.Plan) -> None:
    """Fig. 11 from a given replay and from its own."""
    replay = redplan.verify(fixed_plan)
    target = tmp_path / "fig11.png"
    fig = plot.engine_torques(fixed_plan, replay, file=target)
    assert isinstance(fig, matplotlib.figure.Figure)
    assert is_png(target)
    axes = fig.get_axes()
    assert len(axes) == fixed_plan.scenario.n_links
    # Per joint: the plan's curve (wide, underneath) and the engine's on top, both drawn.
    for i, ax in enumerate(axes):
        curves = {line.get_label(): line for line in ax.get_lines()}
        plan_line, engine_line = curves["plan"], curves["rapier2d"]
        assert plan_line.get_linewidth() > engine_line.get_linewidth()
        assert plan_line.get_zorder() <= engine_line.get_zorder()
        np.testing.assert_array_equal(engine_line.get_ydata(), replay.tau_engine[:, i])
    again = tmp_path / "fig11_own_replay.png"
    plot.engine_torques(fixed_plan, file=again)
    assert is_png(again)


def test_joint_positions_end_at_the_hand(fixed_plan: redplan.Plan) -> None:
    import numpy as np

    points = plot.joint_positions(fixed_plan)
    assert points.shape == (len(fixed_plan), 4, 2)
    np.testing.assert_allclose(points[:, 0], 0.0)
    np.testing.assert_allclose(points[:, -1, 0], fixed_plan.x, atol=1e-9)
    np.testing.assert_allclose(points[:, -1, 1], fixed_plan.y, atol=1e-9)
