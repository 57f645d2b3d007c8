"""Tests for sclerp_qp.planning.repairs.select: the one policy that chooses among candidates."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.planning.context import PlanContext
from sclerp_qp.planning.evaluate import combined_screw_deviation
from sclerp_qp.planning.joint_line import joint_line
from sclerp_qp.planning.options import PlanOptions
from sclerp_qp.planning.repairs import Candidate, RepairProblem, select
from sclerp_qp.planning.tracker import track


class Fixed:
    """A repair that returns the rows it was given and counts its runs."""

    kind: ClassVar[sq.Repair] = sq.Repair.BLEND

    def __init__(self, rows, reached=True, fallback=False, refines=False, solves=3):
        self.rows, self.reached, self.fallback, self.refines = rows, reached, fallback, refines
        self.solves, self.runs, self.seen = solves, 0, None

    def run(self, problem):
        self.runs += 1
        self.seen = problem.reached
        return Candidate(list(self.rows), self.kind, self.solves, self.reached)


@pytest.fixture(scope="module")
def move(baxter):
    """A local Baxter move: the tracker's rows lie on the screw, a joint line does not."""
    q0 = np.array([0.2, -0.5, 0.1, 1.2, -0.3, 0.8, 0.1])
    q1 = q0 + np.array([0.3, 0.2, -0.2, 0.3, 0.2, -0.3, 0.2])
    T0, T1 = baxter.fk(q0), baxter.fk(q1)
    ctx = PlanContext.of(baxter, PlanOptions())
    on = track(ctx, q0, T0, T1)
    assert on.done
    line = joint_line(q0, q1, ctx.bounds.step)
    problem = RepairProblem(ctx, q0, T0, T1, on, [])
    return baxter, problem, np.array(on.rows), np.array(line)


def _deviation(robot, problem, rows):
    poses = np.stack([robot.fk(q) for q in rows])
    return combined_screw_deviation(poses, problem.T_start, problem.T_goal)


def test_the_closest_reached_candidate_is_kept_with_its_deviation_by_fk(move):
    robot, problem, on_rows, line = move
    far = Fixed(line)
    missed = Fixed(on_rows, reached=False)
    chosen = select(problem, [far, missed])
    assert chosen.best is not None
    assert np.array_equal(np.array(chosen.best.rows), line)
    assert chosen.best.deviation == pytest.approx(_deviation(robot, problem, line), rel=1e-9)
    assert chosen.best.deviation > 1e-3 and not chosen.on_screw
    assert chosen.iterations == 6  # an unreached candidate's solves count too


def test_an_on_screw_candidate_ends_the_search_and_a_fallback_runs_only_without_one(move):
    _, problem, on_rows, line = move
    first, after, fallback = Fixed(on_rows), Fixed(line), Fixed(line, fallback=True)
    chosen = select(problem, [first, after, fallback])
    assert chosen.on_screw and (first.runs, after.runs, fallback.runs) == (1, 0, 0)
    none, fallback = Fixed(line, reached=False), Fixed(line, fallback=True)
    chosen = select(problem, [none, fallback])
    assert fallback.runs == 1 and np.array_equal(np.array(chosen.best.rows), line)


def test_a_refining_repair_sees_every_other_reached_candidate_whatever_the_order(move):
    _, problem, _, line = move
    for order in ("refiner first", "refiner last"):
        other, missed = Fixed(line), Fixed(line, reached=False)
        refiner = Fixed(line[::-1], reached=False, refines=True)
        rows = [other, missed]
        select(problem, [refiner, *rows] if order == "refiner first" else [*rows, refiner])
        assert len(refiner.seen) == 1 and np.array_equal(np.array(refiner.seen[0].rows), line)
        assert other.seen == () and refiner.seen[0].deviation > 1e-3
    assert problem.reached == ()  # the problem itself is never changed


def test_a_fallback_given_first_still_runs_only_when_nothing_else_reached(move):
    _, problem, _, line = move
    fallback, other = Fixed(line, fallback=True), Fixed(line)
    chosen = select(problem, [fallback, other])
    assert fallback.runs == 0 and other.runs == 1 and chosen.best is not None


def test_a_candidate_within_max_deviation_is_kept_over_a_closer_one_beyond_it(move, monkeypatch):
    """The user's bound comes first: 16 mm-eq beyond it loses to 20 mm-eq within it."""
    _, problem, _, line = move
    figures = {0: (0.016, 0.001, 0.15), 1: (0.020, 0.020, 0.0)}  # (combined m-eq, m, rad)

    def measured(self, robot, T_start, T_goal):
        deviation, position, orientation = figures[self.iterations]
        return self._replace(deviation=deviation, position=position, orientation=orientation)

    monkeypatch.setattr(Candidate, "measured", measured)
    beyond, within = Fixed(line, solves=0), Fixed(line[::-1].copy(), solves=1)
    for bound, kept in (((0.05, 0.1), within), (None, beyond)):
        ctx = problem.ctx
        opts = PlanOptions(max_deviation=bound).validated()
        bounded = RepairProblem(
            PlanContext(ctx.robot, opts, ctx.bounds, ctx.row, ctx.guarded),
            problem.q_start,
            problem.T_start,
            problem.T_goal,
            problem.blocked,
            [],
        )
        chosen = select(bounded, [beyond, within])  # two row repairs: both run
        assert np.array_equal(np.array(chosen.best.rows), np.array(kept.rows))


def test_a_candidate_that_sinks_into_an_obstacle_is_refused(baxter):
    from sclerp_qp.apps.obstacle_scene import obstacle_task
    from sclerp_qp.ik.collision import ObstacleAvoidance

    task = obstacle_task(baxter)
    through = sq.plan(baxter, task.q_start, task.T_goal).q  # the free path, through the ball
    avoid = ObstacleAvoidance(baxter, [task.obstacle])
    ctx = PlanContext.of(baxter, PlanOptions(obstacles=(task.obstacle,)).validated(), avoid)
    first = track(ctx, task.q_start, baxter.fk(task.q_start), task.T_goal)
    problem = RepairProblem(ctx, task.q_start, baxter.fk(task.q_start), task.T_goal, first, [])
    later = Fixed(through, reached=False, refines=True)
    chosen = select(problem, [Fixed(through), later])
    assert chosen.best is None and later.seen == ()  # nor is it handed on to the path repair
    (reason,) = chosen.refused
    row, pair = avoid.sinking_row(through)
    assert reason.startswith("the blend repair's path (at row") and f"at row {row} " in reason
    assert pair.describe() in reason
