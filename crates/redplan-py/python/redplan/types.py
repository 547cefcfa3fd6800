"""The shapes of the dicts redplan returns, as ``TypedDict``\\ s, and the names it accepts.

The dicts are what the plan file holds (``Plan.to_dict()`` has the same blocks): JSON, so a
number that JSON cannot carry arrives as None. Only a certificate that fails holds one: an
infinite torque ratio or path error (a motion whose torques the model could not compute). Keys a
block leaves out when they say nothing are ``total=False`` below.

Annotate with them, e.g. ``cert: redplan.types.Certificate = plan.certificate``.
"""

from __future__ import annotations

from typing import List, Literal, Optional, TypedDict

from ._redplan import Plan

PlannerName = Literal["paper", "global", "pinv", "fixed"]
"""A planner: the names of ``redplan.PLANNERS``."""

ElbowName = Literal["positive", "negative"]
"""An elbow branch of the inverse kinematics."""

BoundStatus = Literal["proven", "not_proven", "unsupported", "skipped"]
"""What a plan's bound block holds."""


class _CertificateKeys(TypedDict):
    ok: bool
    max_torque_ratio: List[Optional[float]]
    max_torque_ratio_full_limits: List[Optional[float]]
    torque_margin: float
    max_velocity_ratio: List[Optional[float]]
    tolerance: float
    worst_t: float
    worst_joint: int
    points_checked: int
    max_path_error: Optional[float]
    max_rate_error: Optional[float]
    max_torque_residual: float
    max_integration_residual: float
    periodic_gap: Optional[float]
    failures: List[str]


class Certificate(_CertificateKeys, total=False):
    """``Plan.certificate``: the independent check of the written motion.

    ``ok`` is True when every check passed; ``max_torque_ratio`` is the worst |tau_i| / limit_i
    per joint against the limits planned for (less the torque margin, over the model-error box
    when there is one), ``max_torque_ratio_full_limits`` the same against the full limits;
    ``max_velocity_ratio`` has None for a joint without a speed limit; ``worst_t`` (s) and
    ``worst_joint`` (1-based) locate the worst ratio; ``periodic_gap`` is None unless the motion
    is periodic; ``failures`` says why ``ok`` is False. With a model-error box,
    ``max_nominal_torque_ratio`` gives the nominal model's ratios; with torque-rate limits,
    ``max_torque_rate_ratio`` gives |d tau_i / dt| / limit per joint (None for a joint without a
    rate limit, or for a torque that jumps). For an arm with position limits (URDF),
    ``joint_range`` gives the lowest and highest angle (rad) of each joint over the motion.
    With a ``[collision]`` section, ``min_clearance`` (m) is the smallest distance measured
    between the arm and an obstacle or two non-adjacent links, ``closest_pair`` its pair (a
    link's name, an obstacle's or link's name) and ``proven_clearance`` (m) the distance proven
    over the whole motion, between the samples too. For a motion from rest to rest
    (``run.ends = "rest"``), ``seam_interval`` is the [t0, t1] (s) in which the hand runs over the
    seam at the constant speed, as the check found it.
    """

    max_nominal_torque_ratio: List[Optional[float]]
    max_torque_rate_ratio: List[Optional[float]]
    joint_range: List[List[float]]
    min_clearance: float
    proven_clearance: float
    closest_pair: List[str]
    seam_interval: List[float]


class _RunTimesKeys(TypedDict):
    seam_interval: List[float]
    run_in_length: float
    run_out_length: float
    lead_in: float
    lead_out: float
    duration: float


class RunTimes(_RunTimesKeys, total=False):
    """``Plan.run``, for a motion from rest to rest: where the seam lies in time
    (``seam_interval`` [t0, t1], s), the lengths (m) of the run-in, run-out, lead-in and
    lead-out, and the whole motion's ``duration`` (s); with ``run.start`` / ``run.end`` the
    intervals [t0, t1] (s) of the transfers from and to them (``transfer_in``,
    ``transfer_out``)."""

    transfer_in: List[float]
    transfer_out: List[float]


class Contender(TypedDict):
    """One planner's certified speed (m/s) in the global planner's competition."""

    planner: str
    speed: float


class _PlanStatsKeys(TypedDict):
    rollouts: int
    wall_time_s: float
    threads: int


class PlanStats(_PlanStatsKeys, total=False):
    """``Plan.stats``: how the plan was found.

    ``rollouts`` run, ``wall_time_s`` of the search, worker ``threads``; where they apply,
    ``method`` (how the speed was found when not by the planner's own search), ``resolution``
    (where the global planner's search ended, in words), and of the global planner
    ``own_speed`` (its own search's certified speed), ``source`` (whose motion won, when not its
    own) and ``contenders``; of a plan at a given speed, ``headroom`` (1 - its largest torque
    ratio, the most the planner found at that speed).
    """

    method: str
    resolution: str
    own_speed: float
    source: str
    contenders: List[Contender]
    headroom: float


class Resolution(TypedDict):
    """The grid of a refinement level of the speed bound."""

    eta_cells: int
    deta_cells: int
    stages: int


class PlanBound(TypedDict):
    """``Plan.bound``: the proven speed bound and the plan's gap to it.

    ``upper_bound`` (m/s) is None unless ``status`` is ``"proven"``; ``gap`` is
    1 - speed / upper_bound; ``time_s`` is the bound's own time within ``time_budget_s`` (0 when
    skipped); ``why`` says why there is no bound (empty when proven).
    """

    upper_bound: Optional[float]
    gap: Optional[float]
    resolution: Optional[Resolution]
    time_s: float
    time_budget_s: float
    status: BoundStatus
    why: str


class BoundPoint(TypedDict):
    """A point of the bound's anytime curve: the bound (m/s) proven after ``time_s``."""

    time_s: float
    bound: float


class BoundReport(TypedDict):
    """``redplan.bound(...)``: what the speed bound proved.

    No constant hand speed at or above ``upper_bound`` (m/s; None when nothing was proven within
    the budget) keeps every torque within its limit. ``unresolved_below`` is the largest speed
    the last completed level could not rule out; ``eta_rate_range`` (rad/m) the |eta'| proven out
    of reach at speeds from ``eta_rate_range_speed`` up; ``history`` the bound as it tightened;
    ``known_feasible`` the speed the bound was aimed above (``feasible=``); ``relaxed`` what of
    the scenario the proof leaves out, in words.
    """

    upper_bound: Optional[float]
    unresolved_below: Optional[float]
    eta_rate_range: Optional[float]
    eta_rate_range_speed: float
    resolution: Optional[Resolution]
    levels_completed: int
    time_s: float
    history: List[BoundPoint]
    periodic_relaxed: bool
    elbows: List[ElbowName]
    known_feasible: Optional[float]
    relaxed: List[str]


class SpeedFailure(TypedDict):
    """``Verdict.failure``: where (arc length ``s``, m) and why a speed fails, the ``joints``
    involved (1-based) and the worst torque ``ratio`` there where known."""

    s: float
    joints: List[int]
    ratio: Optional[float]
    reason: str


class _SweepRecordKeys(TypedDict):
    index: int
    scenario: str
    planner: PlannerName
    feasible: bool
    speed: Optional[float]
    elbow: Optional[ElbowName]
    max_torque_ratio: Optional[List[Optional[float]]]
    rollouts: Optional[int]
    wall_time_s: float
    reason: Optional[str]


class SweepRecord(_SweepRecordKeys, total=False):
    """One scenario's result in ``redplan.sweep``: None in ``speed``, ``elbow``,
    ``max_torque_ratio`` and ``rollouts`` when no motion keeps the limits (``reason`` says why);
    ``plan`` only with ``keep_plans=True``."""

    plan: Optional[Plan]


__all__ = [
    "BoundPoint",
    "BoundReport",
    "BoundStatus",
    "Certificate",
    "Contender",
    "ElbowName",
    "PlanBound",
    "PlanStats",
    "RunTimes",
    "PlannerName",
    "Resolution",
    "SpeedFailure",
    "SweepRecord",
]
