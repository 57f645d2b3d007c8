"""The blend repair: the screw as a soft task beside a posture on the joint line to the goal."""

from __future__ import annotations

from dataclasses import replace
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from ...geometry.screw import ScrewMotion
from ...geometry.se3 import pose_error
from ..result import Repair
from ..tracker import Track, converge, screw_rows
from .base import Candidate, RepairProblem

WEIGHTS = (0.001, 0.01, 0.1, 1.0, 10.0)
"""Posture weights tried, light to stiff (stiffer stays closer to the joint line)."""

SETTLE = 50
"""Rows at ``T_goal`` and ``q_goal`` after the way, before the final convergence."""


class BlendRepair:
    """Row k targets ``T(tau_k)`` and the posture ``q0 + tau_k (q_goal - q0)`` with a weight.

    Both references reach their goals together, so the rows cannot stall. Up to :data:`SETTLE`
    rows at ``T_goal`` and ``q_goal`` follow, then a final phase without posture converges on
    ``T_goal``. Weights go from light to stiff, for the two nearest goal configurations, until one
    reaches the goal.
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
        motion = ScrewMotion.between(problem.T_start, problem.T_goal)
        joint_rows = np.abs(q_goal - q0) / ctx.bounds.step
        k = max(screw_rows(problem.T_start, problem.T_goal), int(np.ceil(joint_rows.max())))
        weights = replace(ctx.opts.weights, posture=weight)
        q, rows, iterations = q0.copy(), [q0.copy()], 0
        for i in range(1, k + SETTLE + 1):
            tau = min(1.0, i / k)
            box = ctx.bounds.box(q)
            target = motion.at(tau)
            e = pose_error(ctx.robot.kinematics(q)[0], target)
            if tau >= 1.0 and np.linalg.norm(e[:3]) < 1e-3 and np.linalg.norm(e[3:]) < 1e-2:
                break
            posture = q0 + tau * (q_goal - q0) - q
            if i <= k:  # on the way a row's pull is at most its box; settling, a spring on the lag
                posture = np.clip(posture, box.lo - q, box.hi - q)
            dq = ctx.row.solve(q, target, box.lo - q, box.hi - q, posture, weights)
            iterations += 1
            if dq is not None:
                q = np.clip(q + dq, box.lo, box.hi)
            rows.append(q.copy())
        return converge(ctx, rows, problem.T_goal, iterations, max_rows=20)
