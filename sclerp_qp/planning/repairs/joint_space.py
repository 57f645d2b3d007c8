"""The joint-space repair: the last resort, a straight joint-space move to a goal configuration."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ..joint_line import joint_line
from ..result import Repair
from .base import Candidate, RepairProblem


class JointSpaceRepair:
    """Follow the screw as far as it goes, then a joint line to the nearest goal configuration.

    Always inside the limits, as the box is convex; the screw is abandoned there and the deviation
    shows it. Not taken with extra constraints (obstacles, user limits), which a joint line
    ignores. A fallback: it runs only when no earlier repair reached the goal.
    """

    kind: ClassVar[Repair] = Repair.JOINT_SPACE
    fallback: ClassVar[bool] = True
    refines: ClassVar[bool] = False

    def run(self, problem: RepairProblem) -> Candidate | None:
        if problem.ctx.guarded:
            return None
        q_stuck = problem.blocked.rows[-1]
        nearest = min(problem.goals, key=lambda s: float(np.abs(s.q - q_stuck).max()))
        ctx = problem.ctx
        line = joint_line(q_stuck, nearest.q, ctx.bounds.step, ctx.opts.max_iterations)
        note = "finished with a joint-space move"
        reached = bool(np.array_equal(line[-1], nearest.q))
        return Candidate(problem.blocked.rows + line[1:], self.kind, 0, reached, note)
