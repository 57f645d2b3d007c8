"""The path repair: the whole-path optimiser, the closest limit-respecting path it finds."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ...geometry.screw import ScrewMotion
from ..path import PathProblem, initial_paths, optimize_path, tighten_position
from ..path.branch_graph import branch_path
from ..result import Repair
from ..tracker import track
from .base import Candidate, RepairProblem


class PathRepair:
    """Optimise all rows at once toward the screw (:mod:`sclerp_qp.planning.path`).

    Starts: the blocked tracker's rows continued to a goal configuration, joint lines to the goal
    configurations, the screw tracked backwards from each, halves that meet, the branch graph's
    path (:mod:`sclerp_qp.planning.path.branch_graph`; without extra rows) and every path another
    repair reached (it ``refines``: it runs after them, so the result is never farther from the
    screw than theirs). Rows
    keep the joint limits, the step bound and the row QP's extra limits (user limits, obstacle
    clearance) exactly. Where the result leaves the screw in position, a second pass at a low
    orientation weight looks for a path as far in the combined measure but nearer in position
    (:func:`~sclerp_qp.planning.path.tighten_position`; ``position_pass`` of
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
            ctx.row.inequalities if ctx.guarded else None,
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
