"""redplan: the fastest constant hand speed of a redundant planar arm within its torque limits.

Plan the paper's default problem and compare it with the pseudo-inverse controller::

    import redplan

    scenario = redplan.Scenario.default()
    best = redplan.plan(scenario, "paper")          # fastest certified speed
    verdict = redplan.evaluate(scenario, "pinv", best.speed)
    print(best.speed, verdict.feasible, verdict.motion.certificate["max_torque_ratio"])

    replay = redplan.verify(best)                   # second check in the rapier2d engine
    print(replay.ok, replay.torque_difference, replay.hand_drift)

Errors form a small tree: :class:`RedplanError` is the base, :class:`ScenarioError` (also a
``ValueError``) means bad input and names it (``field``, ``value``, ``reason``),
:class:`InfeasibleError` means no motion keeps the torques within their limits. :func:`verify`
replays a plan in the rapier physics engine (dynamics that share no code with redplan's: rapier2d
for a planar arm, rapier3d from the same URDF for a spatial one) and returns a :class:`Replay`; a
plan it rejects is not an error, ``replay.ok`` is False and ``replay.failures`` says why. Figures
are in :mod:`redplan.plot` (needs ``redplan[plot]``). :func:`sweep` plans many scenarios in
parallel and returns a table of records (``examples/dask_sweep.py`` runs the same on a Dask
cluster). :func:`prohibited_area` gives F and G, the bounds of the redundant acceleration, and the
area of the configuration space where they leave none; :func:`bound` the proven upper bound on the
speed. The dicts redplan returns (``Plan.certificate``, ``Plan.stats``, ``Plan.bound``,
``bound()``, ``Verdict.failure``, ``sweep()``'s records) are typed in :mod:`redplan.types`.
"""

from __future__ import annotations

from typing import Any

from . import _redplan, types
from ._map import MapResult, MapRow, map
from ._redplan import (
    PLANNERS,
    InfeasibleError,
    Plan,
    ProhibitedArea,
    RedplanError,
    Replay,
    Scenario,
    ScenarioError,
    SpatialArm,
    Verdict,
    __version__,
    bound,
    prohibited_area,
    verify,
)
from ._sweep import sweep
from .types import PlannerName


def plan(
    scenario: Scenario,
    planner: PlannerName = "paper",
    speed: float | None = None,
    **settings: Any,
) -> Plan:
    return _redplan.plan(scenario, planner, speed, **settings)


def evaluate(
    scenario: Scenario,
    planner: PlannerName,
    speed: float,
    **settings: Any,
) -> Verdict:
    return _redplan.evaluate(scenario, planner, speed, **settings)


# The native functions' documentation, under typed signatures that `help()` shows.
plan.__doc__ = _redplan.plan.__doc__
evaluate.__doc__ = _redplan.evaluate.__doc__

__all__ = [
    "PLANNERS",
    "InfeasibleError",
    "Plan",
    "ProhibitedArea",
    "RedplanError",
    "Replay",
    "Scenario",
    "ScenarioError",
    "SpatialArm",
    "Verdict",
    "__version__",
    "bound",
    "evaluate",
    "plan",
    "prohibited_area",
    "sweep",
    "types",
    "verify",
    "MapResult",
    "MapRow",
    "map",
]

