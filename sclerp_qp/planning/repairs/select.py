"""The one policy that chooses among the repairs' candidates.

The repairs of ``PlanOptions.repairs`` run in order on one :class:`~.base.RepairProblem`. Each
reached candidate is measured once by FK (:meth:`~.base.Candidate.measured`); the one closest to
the screw is kept, the first that lies on it (within the combined tolerance) ends the search,
and a *fallback* repair runs only when nothing reached yet.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

from ...geometry.se3 import combined_tolerance
from .base import Candidate, RepairProblem, RepairStrategy


class Selection(NamedTuple):
    """What the repairs gave.

    Attributes:
        best: The reached candidate closest to the screw, measured; None if none reached.
        iterations: QP solves spent by every repair that ran.
        on_screw: True if ``best`` lies on the screw within the combined tolerance.
    """

    best: Candidate | None
    iterations: int
    on_screw: bool


def select(problem: RepairProblem, strategies: Sequence[RepairStrategy]) -> Selection:
    """Run ``strategies`` on ``problem`` in order and keep the best reached candidate.

    Args:
        problem: The blocked plan's repair problem.
        strategies: The repairs, in the order of ``PlanOptions.repairs``.
    """
    opts = problem.ctx.opts
    on_screw = combined_tolerance(opts.position_tolerance, opts.orientation_tolerance)
    best: Candidate | None = None
    iterations = 0
    for strategy in strategies:
        if strategy.fallback and best is not None:
            continue
        candidate = strategy.run(problem)
        if candidate is None:
            continue
        iterations += candidate.iterations
        if not candidate.reached:
            continue
        candidate = candidate.measured(problem.ctx.robot, problem.T_start, problem.T_goal)
        problem.tried.append(candidate)
        problem.tried_deviation = min(problem.tried_deviation, candidate.deviation)
        if best is None or candidate.deviation < best.deviation:
            best = candidate
        if candidate.deviation <= on_screw:
            break
    return Selection(best, iterations, best is not None and best.deviation <= on_screw)
