"""The damped repair: damped least squares that lets the hand lag where a singularity is near."""

from __future__ import annotations

from dataclasses import replace
from typing import ClassVar

import numpy as np

from ...geometry.screw import ScrewMotion
from ...geometry.se3 import pose_error
from ...ik.pose_loop import drive
from ..result import Repair
from ..tracker import ROW_SOLVES, Track, converge, screw_rows
from .base import Candidate, RepairProblem

DAMPING = 1e-4
"""The damping weight of the rows (the tracker's default is 1e-6)."""

GIVE_UP = (0.05, 0.5)
"""The hand falling this far (m, rad) behind its target means the limits are in the way."""


class DampedRepair:
    """Follow the screw with damped least squares, letting the hand lag where it cannot keep up.

    Near a singularity the exact screw asks for unbounded joint speed; here every row targets the
    next pose on a fixed grid, keeps the best it can reach within its bounds, and moves on, so the
    hand falls behind and off the screw only there (the deviation shows how far). It gives up
    when the hand falls :data:`GIVE_UP` behind. A final phase converges on ``T_goal``.
    """

    kind: ClassVar[Repair] = Repair.DAMPED
    fallback: ClassVar[bool] = False
    refines: ClassVar[bool] = False

    def run(self, problem: RepairProblem) -> Candidate:
        ctx = problem.ctx
        weights = replace(ctx.opts.weights, damping=DAMPING)
        motion = ScrewMotion.between(problem.T_start, problem.T_goal)
        k = screw_rows(problem.T_start, problem.T_goal)
        q, rows, iterations = problem.q_start.copy(), [problem.q_start.copy()], 0
        for i in range(1, k + 1):
            target = motion.at(i / k)
            box = ctx.bounds.box(q)
            row = drive(
                ctx.row,
                ctx.robot.kinematics,
                q,
                target,
                ctx.tolerance,
                box,
                ROW_SOLVES,
                weights=weights,
            )
            iterations += row.solves
            q = row.q
            rows.append(q.copy())
            e = pose_error(ctx.robot.kinematics(q)[0], target)
            if np.linalg.norm(e[:3]) > GIVE_UP[0] or np.linalg.norm(e[3:]) > GIVE_UP[1]:
                return Candidate.of(Track(rows, 0.0, iterations), self.kind)
        return Candidate.of(converge(ctx, rows, problem.T_goal, iterations, max_rows=40), self.kind)
