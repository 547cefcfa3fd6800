"""redplan: the fastest constant hand speed of a redundant planar arm within its torque limits.

Plan the paper's default problem and compare it with the pseudo-inverse controller::

    import redplan

    scenario = redplan.Scenario.default()
    best = redplan.plan(scenario, "paper")          # fastest certified speed
    verdict = redplan.evaluate(scenario, "pinv", best.speed)
    print(best.speed, verdict.feasible, verdict.motion.certificate["max_torque_ratio"])

Errors form a small tree: :class:`RedplanError` is the base, :class:`ScenarioError` (also a
``ValueError``) means bad input and names the field, :class:`InfeasibleError` means no motion keeps
the torques within their limits. Figures are in :mod:`redplan.plot` (needs ``redplan[plot]``).
"""

from __future__ import annotations

from ._redplan import (
    PLANNERS,
    Bounds,
    InfeasibleError,
    Plan,
    RedplanError,
    Scenario,
    ScenarioError,
    Verdict,
    __version__,
    bounds,
    evaluate,
    plan,
)

__all__ = [
    "PLANNERS",
    "Bounds",
    "InfeasibleError",
    "Plan",
    "RedplanError",
    "Scenario",
    "ScenarioError",
    "Verdict",
    "__version__",
    "bounds",
    "evaluate",
    "plan",
    "verify",
]


def verify(plan: Plan) -> None:
    """Replays a plan in the rapier2d physics engine as a second, independent check.

    Not available in this build: the replay is being added to the core and will be wired here.
    """
    raise NotImplementedError(
        "redplan.verify: the rapier2d replay is not part of this build yet; "
        "the plan's certificate (plan.certificate) is the independent RNEA check available now"
    )
