"""The path repair: the whole-path optimiser, the closest limit-respecting path it finds."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from ...geometry.screw import ScrewMotion
from ...ik.collision import margin_scale
from ..context import PlanContext
from ..path import PathProblem, initial_paths, optimize_path, tighten_position
from ..path.branch_graph import branch_path
from ..path.problem import RowConstraints
from ..result import Repair
from ..tracker import track
from .base import Candidate, RepairProblem


def _row_constraints(ctx: PlanContext) -> RowConstraints:
    """The row QP's extra rows for a known displacement: the clearance rows keep the share of the
    safety margin that displacement needs (:func:`~sclerp_qp.ik.collision.margin_scale`), so a
    short move may come nearer than ``clearance + safety_margin``, never nearer than the
    clearance."""
    step = ctx.bounds.step

    def rows(q: NDArray, dq: NDArray) -> tuple[NDArray, NDArray]:
        return ctx.row.inequalities(q, margin_scale(dq, step))

    return rows


class PathRepair:
    """Optimise all rows at once toward the screw (:mod:`sclerp_qp.planning.path`).

    Starts: the blocked tracker's rows continued to a goal configuration, joint lines to the goal
    configurations, the screw tracked backwards from each, halves that meet, the branch graph's
    path (:mod:`sclerp_qp.planning.path.branch_graph`; without extra rows) and every path another
    repair reached (it ``refines``: it runs
    after them, so the result is never farther from the screw than theirs). Rows keep the joint
    limits, the step bound and the row QP's extra limits (user limits, obstacle clearance)
    exactly; a clearance row keeps the share of the safety margin its step needs
    (:func:`_row_constraints`). Where the result leaves the screw in position, a second pass at
    a low orientation weight looks for a path as far in the combined measure but nearer in
    position (:func:`~sclerp_qp.planning.path.tighten_position`; ``position_pass`` of
    ``PlanOptions.path_optimizer``).
    """

    kind: ClassVar[Repair] = Repair.PATH
    fallback: ClassVar[bool] = False
    refines: ClassVar[bool] = True

    def run(self, problem: RepairProblem) -> Candidate:
        ctx = problem.ctx
        opts, bounds = ctx.opts, ctx.bounds
        path = PathProblem(
            ctx.robot,
            ScrewMotion.between(problem.T_start, problem.T_goal),
            problem.T_goal,
            bounds.lower,
            bounds.upper,
            bounds.step,
            ctx.row,
            opts.position_tolerance,
            opts.orientation_tolerance,
            _row_constraints(ctx) if ctx.guarded else None,
        )
        starts = initial_paths(
            path,
            problem.q_start,
            [g.q for g in problem.goals],
            problem.blocked.rows,
            lambda q, T_from, T_to: track(ctx, q, T_from, T_to).rows,
        )
        starts += [np.array(c.rows) for c in problem.reached]
        if not ctx.guarded and not ctx.out_of_time:  # the graph ignores extra rows
            rng = np.random.default_rng(opts.seed)
            goals = [g.q for g in problem.goals]
            waypoints = opts.path_optimizer.waypoints
            branch = branch_path(path, problem.q_start, goals, rng, waypoints=waypoints)
            if branch is not None:
                starts.append(branch)
        # The planner measures the chosen path itself: no separate deviations here.
        deadline = ctx.deadline
        best = optimize_path(
            path,
            problem.q_start,
            starts,
            opts.path_optimizer,
            separate_deviations=False,
            deadline=deadline,
        )
        if best is None or not best.reached:
            solves = 0 if best is None else best.qp_solves
            return Candidate([problem.q_start.copy()], self.kind, solves, False)
        if opts.path_optimizer.position_pass:
            ceiling = problem.reached_deviation
            best = tighten_position(
                path, problem.q_start, best, starts, opts.path_optimizer, ceiling, deadline
            )
        note = ""
        if best.out_of_time:
            note = (
                f"the path repair stopped at the time budget ({opts.time_budget:g} s): its path "
                "is the best it had found by then"
            )
        return Candidate(list(best.rows), self.kind, best.qp_solves, True, note)
