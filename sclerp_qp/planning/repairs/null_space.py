"""The null-space repair: the screw tracked again, the redundancy steered to a goal."""

from __future__ import annotations

from typing import ClassVar

from ..result import Repair
from ..tracker import track
from .base import Candidate, RepairProblem


class NullSpaceRepair:
    """Track the screw from ``q_start`` with a posture term toward the nearest goal configuration.

    The posture acts in the task's null space, so where it succeeds the rows lie on the screw
    within the tolerances: the limits blocked only the branch the plain tracker took.
    """

    kind: ClassVar[Repair] = Repair.NULL_SPACE
    fallback: ClassVar[bool] = False
    refines: ClassVar[bool] = False

    def run(self, problem: RepairProblem) -> Candidate:
        q_goal = problem.goals[0].q
        attempt = track(problem.ctx, problem.q_start, problem.T_start, problem.T_goal, q_goal)
        return Candidate.of(attempt, self.kind)
