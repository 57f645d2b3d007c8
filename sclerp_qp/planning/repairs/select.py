"""The one policy that chooses among the repairs' candidates.

The repairs of ``PlanOptions.repairs`` run on one :class:`~.base.RepairProblem`, in three
rounds, each in the order given:

1. every repair that neither refines nor is a fallback (the row repairs);
2. every repair that ``refines`` (the path repair), each with the reached candidates of round 1
   as :attr:`~.base.RepairProblem.reached` (its starts, and the deviation it must beat);
3. the fallbacks, only when nothing reached the goal.

Each reached candidate is measured once by FK (:meth:`~.base.Candidate.measured`); the one closest
to the screw is kept (the earlier on a tie), and the first that lies on it (within the combined
tolerance) ends the search. So the order of ``PlanOptions.repairs`` decides only which of the
row repairs runs first, and among candidates equally close; a repair's inputs never depend on it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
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
    """Run ``strategies`` on ``problem`` in the rounds of the module docstring; keep the best.

    Args:
        problem: The blocked plan's repair problem (its ``reached`` is filled in here).
        strategies: The repairs, in the order of ``PlanOptions.repairs``.
    """
    opts = problem.ctx.opts
    on_screw = combined_tolerance(opts.position_tolerance, opts.orientation_tolerance)
    rows_first = [s for s in strategies if not s.refines and not s.fallback]
    refining = [s for s in strategies if s.refines and not s.fallback]
    fallbacks = [s for s in strategies if s.fallback]
    reached: list[Candidate] = []
    iterations = 0

    def run(strategies: Sequence[RepairStrategy], seen: RepairProblem) -> bool:
        """Run each in turn until one lies on the screw (then True)."""
        nonlocal iterations
        for strategy in strategies:
            candidate = strategy.run(seen)
            if candidate is None:
                continue
            iterations += candidate.iterations
            if candidate.reached:
                reached.append(candidate.measured(seen.ctx.robot, seen.T_start, seen.T_goal))
                if reached[-1].deviation <= on_screw:
                    return True
        return False

    done = run(rows_first, problem)
    if not done:
        done = run(refining, replace(problem, reached=tuple(reached)))
    if not done and not reached:
        run(fallbacks, problem)
    best = min(reached, key=lambda c: c.deviation, default=None)  # the earlier on a tie
    return Selection(best, iterations, best is not None and best.deviation <= on_screw)
