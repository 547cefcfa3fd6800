"""``redplan.sweep``: many scenarios planned in parallel, as a table of result records."""

from __future__ import annotations

import importlib
from typing import Any, Iterable, Literal, overload

from . import _redplan
from ._redplan import Scenario
from .types import PlannerName, SweepRecord


@overload
def sweep(
    scenarios: Iterable[Scenario],
    planner: PlannerName = ...,
    workers: int | None = ...,
    *,
    keep_plans: bool = ...,
    as_frame: Literal[False] = ...,
    **settings: Any,
) -> list[SweepRecord]: ...


@overload
def sweep(
    scenarios: Iterable[Scenario],
    planner: PlannerName = ...,
    workers: int | None = ...,
    *,
    keep_plans: bool = ...,
    as_frame: Literal[True],
    **settings: Any,
) -> Any: ...


def sweep(
    scenarios: Iterable[Scenario],
    planner: PlannerName = "global",
    workers: int | None = None,
    *,
    keep_plans: bool = False,
    as_frame: bool = False,
    **settings: Any,
) -> Any:
    """Plans every scenario with ``planner`` (default ``"global"``) and returns one record per
    scenario, in the order given.

    A record is a dict (:class:`redplan.types.SweepRecord`): ``index``, ``scenario`` (its name),
    ``planner``, ``feasible``, ``speed`` (the certified speed in m/s, None when no motion keeps
    the torque limits), ``elbow``, ``max_torque_ratio`` (per joint), ``rollouts``,
    ``wall_time_s`` and ``reason`` (why there is no motion); with ``keep_plans=True`` also
    ``plan`` (the :class:`Plan`, or None). An infeasible scenario is a record, not an error; bad
    input raises :class:`ScenarioError` whose ``field`` starts with the scenario's index
    (``scenarios[3].arm.links[1].mass``).

    The planning runs in Rust with the GIL released, on ``workers`` threads (default: one per
    core); the speeds are the same for any number of them, and the same as :func:`plan` gives for
    each scenario. Keywords override the planner's settings as for :func:`plan` (e.g.
    ``eta_count=72`` for the fixed planner).

    With ``as_frame=True`` the records come as a ``pandas.DataFrame`` (one row per scenario;
    needs pandas, ``pip install pandas``); ``pandas.DataFrame(records)`` does the same by hand.
    To spread a sweep over a cluster, see ``examples/dask_sweep.py``: every worker runs
    ``sweep`` on its share, and scenarios and plans pickle.
    """
    records: list[SweepRecord] = _redplan.sweep(
        list(scenarios), planner, workers, keep_plans, **settings
    )
    if not as_frame:
        return records
    try:
        pandas = importlib.import_module("pandas")
    except ImportError as e:
        raise ImportError(
            "redplan.sweep(..., as_frame=True) needs pandas (pip install pandas); "
            "without it, call sweep without as_frame to get the list of records"
        ) from e
    return pandas.DataFrame(records)
