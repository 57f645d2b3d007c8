"""The one policy that chooses among the repairs' candidates.

The repairs of ``PlanOptions.repairs`` run on one :class:`~.base.RepairProblem`, in three
rounds, each in the order given:

1. every repair that neither refines nor is a fallback (the row repairs);
2. every repair that ``refines`` (the path repair), each with the reached candidates of round 1
   as :attr:`~.base.RepairProblem.reached` (its starts, and the deviation it must beat);
3. the fallbacks, only when nothing reached the goal.

A reached candidate with a row closer to an obstacle (or two watched links to each other) than
the clearance, or than at the start where the start is nearer
(:meth:`~sclerp_qp.ik.collision.ObstacleAvoidance.sinking_row`), is refused: no repair's path
sinks into an obstacle. Each other reached candidate is measured once by FK
(:meth:`~.base.Candidate.measured`). Candidates within ``PlanOptions.max_deviation`` come first;
among them (or, when none is, among all) the one closest to the screw is kept (the earlier on a
tie), and the first that lies on it (within the combined tolerance) ends the search. So the
order of ``PlanOptions.repairs`` decides only which of the row repairs runs first, and among
candidates equally close; a repair's inputs never depend on it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import NamedTuple

from ...geometry.se3 import combined_tolerance
from ...ik.collision import sinking_sentence
from .base import Candidate, RepairProblem, RepairStrategy


class Selection(NamedTuple):
    """What the repairs gave.

    Attributes:
        best: The reached candidate kept (see the module), measured; None if none reached.
        iterations: QP solves spent by every repair that ran.
        on_screw: True if ``best`` lies on the screw within the combined tolerance.
        refused: Why reached candidates were refused (each names the repair, row and pair).
    """

    best: Candidate | None
    iterations: int
    on_screw: bool
    refused: tuple[str, ...] = ()


def select(problem: RepairProblem, strategies: Sequence[RepairStrategy]) -> Selection:
    """Run ``strategies`` on ``problem`` in the rounds of the module docstring; keep the best.

    Args:
        problem: The blocked plan's repair problem (its ``reached`` is filled in here).
        strategies: The repairs, in the order of ``PlanOptions.repairs``.
    """
    ctx = problem.ctx
    opts = ctx.opts
    on_screw = combined_tolerance(opts.position_tolerance, opts.orientation_tolerance)
    refused: list[str] = []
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
            if not candidate.reached:
                continue
            sink = None if ctx.avoid is None else ctx.avoid.sinking_row(candidate.rows)
            if sink is not None:
                refused.append(f"the {candidate.repair} repair's path ({sinking_sentence(*sink)})")
                continue
            reached.append(candidate.measured(ctx.robot, seen.T_start, seen.T_goal))
            if reached[-1].deviation <= on_screw:
                return True
        return False

    done = run(rows_first, problem)
    if not done:
        done = run(refining, replace(problem, reached=tuple(reached)))
    if not done and not reached:
        run(fallbacks, problem)
    best = min(reached, key=lambda c: _rank(c, opts.max_deviation), default=None)  # earlier on tie
    kept = best is not None and best.deviation <= on_screw
    return Selection(best, iterations, kept, tuple(refused))


def _rank(candidate: Candidate, bound: tuple[float, float] | None) -> tuple[bool, float]:
    """Within ``max_deviation`` first (False sorts first), then the closest to the screw."""
    beyond = bound is not None and (
        candidate.position > bound[0] or candidate.orientation > bound[1]
    )
    return beyond, candidate.deviation
