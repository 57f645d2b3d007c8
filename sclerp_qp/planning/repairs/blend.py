"""The blend repair: the screw as a soft task beside a posture on the joint line to the goal."""

from __future__ import annotations

from dataclasses import replace
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from ...geometry.screw import ScrewMotion
from ..result import Repair
from ..soft_screw import soft_screw_rows
from ..tracker import Track, converge, screw_rows
from .base import Candidate, RepairProblem

WEIGHTS = (0.001, 0.01, 0.1, 1.0, 10.0)
"""Posture weights tried, light to stiff (stiffer stays closer to the joint line)."""

SETTLE = 50
"""Rows at ``T_goal`` and ``q_goal`` after the way (until within the tolerances), before the
final convergence."""


class BlendRepair:
    """Row k targets ``T(tau_k)`` and the posture ``q0 + tau_k (q_goal - q0)`` with a weight.

    Both references reach their goals together, so the rows cannot stall
    (:func:`~sclerp_qp.planning.soft_screw.soft_screw_rows`). Up to :data:`SETTLE` rows at
    ``T_goal`` and ``q_goal`` follow, then a final phase without posture converges on ``T_goal``.
    Weights go from light to stiff, for the two nearest goal configurations, until one reaches
    the goal.
    """

    kind: ClassVar[Repair] = Repair.BLEND
    fallback: ClassVar[bool] = False
    refines: ClassVar[bool] = False

    def run(self, problem: RepairProblem) -> Candidate | None:
        iterations = 0
        for weight in WEIGHTS:
            for sol in problem.goals[:2]:
                attempt = self._blend(problem, sol.q, weight)
                iterations += attempt.iterations
                if attempt.done:
                    return Candidate(attempt.rows, self.kind, iterations, True)
        return Candidate([problem.q_start.copy()], self.kind, iterations, False)

    def _blend(self, problem: RepairProblem, q_goal: NDArray, weight: float) -> Track:
        ctx, q0 = problem.ctx, problem.q_start
        joint_rows = np.abs(q_goal - q0) / ctx.bounds.step
        k = max(screw_rows(problem.T_start, problem.T_goal), int(np.ceil(joint_rows.max())))
        rows, solves = soft_screw_rows(
            ctx.row,
            ctx.robot.kinematics,
            ScrewMotion.between(problem.T_start, problem.T_goal),
            q0,
            q_goal,
            ctx.bounds.box,
            replace(ctx.opts.weights, posture=weight),
            k,
            SETTLE,
            ctx.tolerance,
        )
        return converge(ctx, rows, problem.T_goal, solves, max_rows=20)
