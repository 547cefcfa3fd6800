"""``redplan.map``: where to put the seam, as typed rows."""

from __future__ import annotations

import os
from typing import Literal, Optional, Tuple, TypedDict, Union, cast

from . import _redplan
from ._redplan import Scenario
from .types import ElbowName, PlannerName


class MapRow(TypedDict):
    """One placement of the path and what planning it gave."""

    ix: int
    """Index along x."""
    iy: int
    """Index along y."""
    k: int
    """Rotation index."""
    x: float
    """The path's reference point x (m)."""
    y: float
    """The path's reference point y (m)."""
    angle: float
    """Rotation of the path about its reference point (rad): 2 pi k / rotations."""
    status: Literal["certified", "unreachable", "no_motion"]
    """``certified``, ``unreachable`` (part of the path is out of the arm's reach) or ``no_motion``
    (no motion within the torque limits)."""
    speed: Optional[float]
    """The certified speed (m/s); None unless certified."""
    elbow: Optional[ElbowName]
    """The elbow branch of the certified motion; None unless certified."""
    reason: Optional[str]
    """Why there is no motion; None when certified."""


class MapResult(TypedDict):
    """What :func:`map` returns."""

    rows: list[MapRow]
    """One row per placement: x fastest, then y, then the rotation."""
    best: Optional[MapRow]
    """The fastest row (the first on a tie); None when no placement is certified."""
    resumed: int
    """Rows read from the CSV of an earlier, interrupted run (not planned again)."""


def map(
    scenario: Scenario,
    x: Tuple[float, float, int],
    y: Tuple[float, float, int],
    rotations: int = 1,
    planner: PlannerName = "global",
    csv: Union[str, os.PathLike[str], None] = None,
    workers: Optional[int] = None,
) -> MapResult:
    """Places the scenario's path over a grid of the workspace and plans every placement, as
    ``redplan map`` does, with the same numbers.

    The path's reference point (the centre of its bounding box as written; for a circle, its
    centre) goes to each grid point and the path is turned about it by 2 pi k / ``rotations``,
    k = 0 .. rotations - 1. ``x`` and ``y`` are ``(min, max, n)``: n points from min to max, both
    included (n = 1 is the midpoint), min < max, 1 <= n <= 1000; 1 <= rotations <= 360 and at
    most 1 000 000 placements in all. A bad grid raises :class:`ScenarioError` naming ``x``,
    ``y`` or ``rotations``.

    A placement out of the arm's reach, or without a motion within the torque limits, is a row
    with the reason, not an error. With ``csv`` the rows also go to that file, the same bytes
    ``redplan map`` writes to its ``map.csv``: written as placements finish, so an interrupted map
    continues from it (``resumed`` counts the rows read back). What it reads back is checked: a
    CSV of another map, a row edited or copied from another map (it does not match its
    ``row_fnv1a64``), or a fastest row that does not plan again to the same raises
    :class:`ScenarioError` naming the file and the line, and the file is left as it is. Maps are of
    planar arms: a spatial (URDF) scenario raises :class:`ScenarioError` with ``field``
    ``arm.urdf``. The planning runs in Rust with the GIL released on ``workers`` threads
    (default: one per core); the rows do not depend on their number.
    """
    result = _redplan.map(scenario, x, y, rotations, planner, csv, workers)
    return cast(MapResult, result)
