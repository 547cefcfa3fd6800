"""The paper's figures for any plan (needs ``pip install redplan[plot]``).

Every function builds a :class:`matplotlib.figure.Figure` without pyplot, so nothing needs a
display (PNG output goes through the Agg renderer), returns it, and saves it when ``file`` is given.

- :func:`configuration_space` - Fig. 4: the prohibited area and the path at the plan's speed.
- :func:`redundancy_acceleration` - Fig. 5: Ra with its bounds F and G along the path.
- :func:`stroboscope` - Figs. 6 and 9: the arm's motion with the hand path.
- :func:`joint_torques` - Figs. 7 and 8: joint torques against their limits, optionally
  compared with another motion (the pseudo-inverse one at the same speed).
- :func:`engine_torques` - Fig. 11: the torques the rapier2d physics engine needs for the plan
  (from :func:`redplan.verify`) next to the plan's and the limits.
- :func:`paper_figures` - all of them for one plan, saved to a directory.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

try:
    from matplotlib.figure import Figure
except ImportError as error:  # pragma: no cover - depends on the environment
    raise ImportError(
        "redplan.plot needs matplotlib: pip install 'redplan[plot]'"
    ) from error

from ._redplan import Plan, Replay, evaluate, prohibited_area, verify

__all__ = [
    "configuration_space",
    "engine_torques",
    "joint_positions",
    "joint_torques",
    "paper_figures",
    "redundancy_acceleration",
    "stroboscope",
]

StrPath = Union[str, "os.PathLike[str]"]

_PLAN_COLOUR = "tab:red"
_COMPARE_COLOUR = "tab:blue"
_PROHIBITED_GREY = "0.7"


def _finish(fig: Figure, file: Optional[StrPath], dpi: int) -> Figure:
    fig.tight_layout()
    if file is not None:
        fig.savefig(file, dpi=dpi)
    return fig


def _title(plan: Plan) -> str:
    status = "certified" if plan.feasible else "NOT feasible"
    return f"{plan.planner} planner, {plan.speed:.4f} m/s ({status}), {plan.elbow} elbow"


def joint_positions(plan: Plan) -> npt.NDArray[np.float64]:
    """Positions of the base, every joint and the hand, shape (N, n + 1, 2), by forward kinematics
    of the plan's joint angles and link lengths."""
    q = plan.q
    lengths = np.asarray(plan.scenario.link_lengths, dtype=np.float64)
    theta = np.cumsum(q, axis=1)
    steps = np.stack([lengths * np.cos(theta), lengths * np.sin(theta)], axis=-1)
    points = np.zeros((q.shape[0], q.shape[1] + 1, 2))
    points[:, 1:, :] = np.cumsum(steps, axis=1)
    return points


def configuration_space(
    plan: Plan,
    *,
    s_count: int = 100,
    eta_count: int = 181,
    rv_count: int = 161,
    eta_span: Optional[float] = None,
    rv_span: Optional[float] = None,
    file: Optional[StrPath] = None,
    dpi: int = 120,
) -> Figure:
    """Fig. 4: the configuration space (s, eta, Rv) at the plan's speed with the prohibited area
    (grey: no Ra keeps every torque within its limit) and the plan's path (red).

    The space is three-dimensional, so it is shown in two cuts that both contain the path: top,
    (s, eta) at the path's own Rv(s); bottom, (s, Rv) at the path's own eta(s). A feasible plan
    stays in the white area of both. ``eta_span`` (rad) and ``rv_span`` (rad/s) are the half-widths
    of the grids (default: pi around the path, and the paper planner's ``rv_range``, widened to
    hold the path).
    """
    scenario = plan.scenario
    s_grid = np.linspace(0.0, scenario.path_length, s_count)
    eta_path = np.interp(s_grid, plan.s, plan.eta)
    rv_path = np.interp(s_grid, plan.s, plan.rv)
    eta_half = np.pi if eta_span is None else float(eta_span)
    if rv_span is None:
        searched = max(abs(x) for x in scenario.planner["paper"]["rv_range"])
        rv_half = max(searched, 1.5 * float(np.max(np.abs(plan.rv))))
    else:
        rv_half = float(rv_span)
    eta_centre = 0.5 * (float(np.min(plan.eta)) + float(np.max(plan.eta)))
    eta_grid = np.linspace(eta_centre - eta_half, eta_centre + eta_half, eta_count)
    rv_grid = np.linspace(-rv_half, rv_half, rv_count)

    cut_eta = np.zeros((eta_count, s_count), dtype=bool)
    cut_rv = np.zeros((rv_count, s_count), dtype=bool)
    for k, s in enumerate(s_grid):
        cut_eta[:, k] = prohibited_area(
            scenario, float(s), plan.speed, eta_grid, [rv_path[k]], plan.elbow
        ).prohibited[:, 0]
        cut_rv[:, k] = prohibited_area(
            scenario, float(s), plan.speed, [eta_path[k]], rv_grid, plan.elbow
        ).prohibited[0, :]

    fig = Figure(figsize=(8.0, 7.0))
    top, bottom = fig.subplots(2, 1, sharex=True)
    s_mm = 1e3 * s_grid
    for ax, cut, grid, path, label in (
        (top, cut_eta, eta_grid, eta_path, "hand orientation eta [rad]"),
        (bottom, cut_rv, rv_grid, rv_path, "redundant velocity Rv [rad/s]"),
    ):
        ax.contourf(
            s_mm,
            grid,
            cut.astype(float),
            levels=[0.5, 1.5],
            colors=[_PROHIBITED_GREY],
        )
        ax.plot(s_mm, path, color=_PLAN_COLOUR, lw=1.8, label="path of the plan")
        ax.set_ylabel(label)
        ax.set_xlim(s_mm[0], s_mm[-1])
        ax.set_ylim(grid[0], grid[-1])
    top.set_title(
        f"Configuration space at {plan.speed:.4f} m/s (grey: prohibited area)\n{_title(plan)}",
        fontsize=10,
    )
    top.legend(loc="upper right", fontsize=8)
    bottom.set_xlabel("arc length s [mm]")
    return _finish(fig, file, dpi)


def _robust_limits(*series: npt.NDArray[np.float64]) -> tuple[float, float]:
    values = np.concatenate([x[np.isfinite(x)] for x in series])
    if values.size == 0:
        return -1.0, 1.0
    lo, hi = np.percentile(values, [1.0, 99.0])
    pad = 0.1 * max(hi - lo, 1e-9)
    return float(lo - pad), float(hi + pad)


def redundancy_acceleration(
    plan: Plan, *, file: Optional[StrPath] = None, dpi: int = 120
) -> Figure:
    """Fig. 5: the redundant acceleration Ra along the path with its bounds F (lower) and G
    (upper) from the torque limits; Ra outside [F, G] would break a limit."""
    t_ms = 1e3 * plan.t
    ra, lower, upper = plan.ra, plan.ra_min, plan.ra_max
    fig = Figure(figsize=(8.0, 4.0))
    ax = fig.subplots()
    lo, hi = _robust_limits(ra, lower, upper)
    # Shade what the limits forbid: above G and below F.
    ax.fill_between(t_ms, np.clip(upper, lo, hi), hi, color="0.9", lw=0)
    ax.fill_between(t_ms, lo, np.clip(lower, lo, hi), color="0.9", lw=0)
    ax.plot(t_ms, upper, color="tab:green", lw=1.2, label="G (upper bound)")
    ax.plot(t_ms, lower, color="tab:purple", lw=1.2, label="F (lower bound)")
    ax.plot(t_ms, ra, color=_PLAN_COLOUR, lw=1.6, label="Ra")
    ax.set_ylim(lo, hi)
    ax.set_xlim(t_ms[0], t_ms[-1])
    ax.set_xlabel("time t [ms]")
    ax.set_ylabel("redundant acceleration [rad/s^2]")
    ax.set_title(f"Redundant acceleration on the path\n{_title(plan)}", fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    return _finish(fig, file, dpi)


def stroboscope(
    plan: Plan,
    *,
    frames: int = 24,
    file: Optional[StrPath] = None,
    dpi: int = 120,
) -> Figure:
    """Figs. 6 and 9: the arm drawn at ``frames`` instants evenly spread in time (later ones
    darker), with the hand path; left the whole arm, right a close-up of the hand."""
    points = joint_positions(plan)
    fig = Figure(figsize=(11.0, 5.0))
    whole, close = fig.subplots(1, 2)
    picks = np.unique(np.linspace(0, len(plan) - 1, max(frames, 2)).round().astype(int))
    for ax in (whole, close):
        for rank, k in enumerate(picks):
            shade = 0.2 + 0.8 * rank / max(len(picks) - 1, 1)
            ax.plot(
                points[k, :, 0],
                points[k, :, 1],
                "-o",
                color=(0.1, 0.2, 0.6, shade),
                lw=1.2,
                ms=3,
            )
        ax.plot(plan.x, plan.y, color=_PLAN_COLOUR, lw=1.8, label="hand path")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    whole.plot([0.0], [0.0], "ks", ms=6, label="base")
    whole.set_title("the whole arm", fontsize=9)
    # Close-up: the last link and the hand path.
    last_link = points[picks][:, -2:, :].reshape(-1, 2)
    centre = 0.5 * (last_link.min(axis=0) + last_link.max(axis=0))
    half = 0.6 * float(np.max(last_link.max(axis=0) - last_link.min(axis=0))) + 1e-4
    close.set_xlim(centre[0] - half, centre[0] + half)
    close.set_ylim(centre[1] - half, centre[1] + half)
    close.set_aspect("equal", adjustable="box")
    whole.set_aspect("equal", adjustable="datalim")
    close.set_title("close-up of the last link and the hand", fontsize=9)
    whole.legend(loc="best", fontsize=8)
    fig.suptitle(f"Motion of the arm: {_title(plan)}", fontsize=10)
    return _finish(fig, file, dpi)


def joint_torques(
    plan: Plan,
    *,
    compare: Optional[Plan] = None,
    labels: Sequence[str] = ("plan", "compared"),
    file: Optional[StrPath] = None,
    dpi: int = 120,
) -> Figure:
    """Figs. 7 and 8: each joint's torque over time against its limits (dashed). ``compare``
    overlays a second motion, e.g. ``evaluate(scenario, "pinv", plan.speed).motion``, the
    pseudo-inverse controller at the same speed."""
    limits = plan.scenario.torque_limits
    n = len(limits)
    fig = Figure(figsize=(8.0, 2.2 * n + 0.6))
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    t_ms = 1e3 * plan.t
    tau = plan.tau
    other = None if compare is None else (1e3 * compare.t, compare.tau)
    for i, ax in enumerate(axes):
        lo, hi = limits[i]
        ax.axhline(hi, color="k", ls="--", lw=1.0)
        ax.axhline(lo, color="k", ls="--", lw=1.0)
        if other is not None:
            ax.plot(other[0], other[1][:, i], color=_COMPARE_COLOUR, lw=1.2, label=labels[1])
        ax.plot(t_ms, tau[:, i], color=_PLAN_COLOUR, lw=1.5, label=labels[0])
        ax.set_ylabel(f"tau{i + 1} [N m]")
        peak = max(abs(lo), abs(hi))
        if other is not None:
            peak = max(peak, float(np.max(np.abs(other[1][:, i]))))
        ax.set_ylim(-1.15 * peak, 1.15 * peak)
    axes[-1].set_xlabel("time t [ms]")
    title = f"Joint torques and their limits\n{_title(plan)}"
    if compare is not None:
        title += f"\ncompared: {_title(compare)}"
        axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title(title, fontsize=10)
    return _finish(fig, file, dpi)


def engine_torques(
    plan: Plan,
    replay: Optional[Replay] = None,
    *,
    file: Optional[StrPath] = None,
    dpi: int = 120,
) -> Figure:
    """Fig. 11: per joint, the torque the rapier2d engine needs for the planned motion next to
    the plan's torque and the limits (dashed). The plan is drawn wide and light underneath, so
    the engine's curve stays visible where the two coincide. ``replay`` defaults to
    ``verify(plan)``."""
    if replay is None:
        replay = verify(plan)
    limits = plan.scenario.torque_limits
    n = len(limits)
    fig = Figure(figsize=(8.0, 2.2 * n + 0.8))
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    t_plan, tau_plan = 1e3 * plan.t, plan.tau
    t_engine, tau_engine = 1e3 * replay.t, replay.tau_engine
    difference = replay.torque_difference
    for i, ax in enumerate(axes):
        lo, hi = limits[i]
        ax.axhline(hi, color="k", ls="--", lw=1.0)
        ax.axhline(lo, color="k", ls="--", lw=1.0, label="limits" if i == 0 else None)
        ax.plot(
            t_plan, tau_plan[:, i], color=_PLAN_COLOUR, lw=4.0, alpha=0.35, label="plan"
        )
        ax.plot(
            t_engine,
            tau_engine[:, i],
            color=_COMPARE_COLOUR,
            lw=1.2,
            label="rapier2d",
        )
        ax.set_ylabel(f"tau{i + 1} [N m]")
        ax.text(
            0.01,
            0.03,
            f"max |rapier2d - plan| = {difference[i]:.1e} of the limit",
            transform=ax.transAxes,
            fontsize=8,
            bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8},
        )
        peak = max(abs(lo), abs(hi), float(np.max(np.abs(tau_engine[:, i]), initial=0.0)))
        # Room inside the frame for the legend above the upper limit and the note below the lower.
        ax.set_ylim(-1.4 * peak, 1.4 * peak)
    axes[-1].set_xlabel("time t [ms]")
    axes[0].legend(loc="upper right", fontsize=8, ncol=3)
    verdict = "replay ok" if replay.ok else "replay FAILED"
    axes[0].set_title(
        f"Joint torques needed by the rapier2d engine ({verdict}, hand drift "
        f"{replay.hand_drift:.2e} m)\n{_title(plan)}",
        fontsize=10,
    )
    return _finish(fig, file, dpi)


def paper_figures(
    plan: Plan,
    directory: StrPath,
    *,
    compare: Optional[Plan] = None,
    replay: Optional[Replay] = None,
    prefix: str = "",
    dpi: int = 120,
) -> dict[str, Path]:
    """Saves Figs. 4-9 and 11 for ``plan`` as PNG files in ``directory`` (created if needed) and
    returns their paths by name. ``compare`` defaults to the pseudo-inverse motion at the plan's
    speed, ``replay`` to ``verify(plan)``."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    if compare is None:
        compare = evaluate(plan.scenario, "pinv", plan.speed).motion
    files = {
        "configuration_space": out / f"{prefix}fig4_configuration_space.png",
        "redundancy_acceleration": out / f"{prefix}fig5_redundancy_acceleration.png",
        "stroboscope": out / f"{prefix}fig6_stroboscope.png",
        "joint_torques": out / f"{prefix}fig7_joint_torques.png",
        "engine_torques": out / f"{prefix}fig11_engine_torques.png",
    }
    configuration_space(plan, file=files["configuration_space"], dpi=dpi)
    redundancy_acceleration(plan, file=files["redundancy_acceleration"], dpi=dpi)
    stroboscope(plan, file=files["stroboscope"], dpi=dpi)
    joint_torques(plan, file=files["joint_torques"], dpi=dpi)
    engine_torques(plan, replay, file=files["engine_torques"], dpi=dpi)
    if compare is not None:
        files["compared_torques"] = out / f"{prefix}fig8_compared_torques.png"
        files["compared_stroboscope"] = out / f"{prefix}fig9_compared_stroboscope.png"
        joint_torques(
            plan,
            compare=compare,
            labels=(plan.planner, compare.planner),
            file=files["compared_torques"],
            dpi=dpi,
        )
        stroboscope(compare, file=files["compared_stroboscope"], dpi=dpi)
    return files
