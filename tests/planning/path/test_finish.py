"""Tests for sclerp_qp.planning.path.finish: the goal's polish on the plan's row QP, by FK."""

import mink
import numpy as np

import sclerp_qp as sq
from sclerp_qp.geometry.se3 import pose_error
from sclerp_qp.ik.row_qp import RowQP
from sclerp_qp.planning import path as po
from sclerp_qp.planning.path.finish import polish_goal


def _off_goal(robot, counting_row, slow=None):
    """A two-row path whose last row is 0.05 rad a joint from a configuration at the goal."""
    q0 = np.array([0.1, 0.2, -0.1, -1.5, 0.1, 1.4, 0.3])
    q_goal = q0 + 0.1
    problem = po.path_problem(robot, q0, robot.fk(q_goal))
    limits = [] if slow is None else [mink.VelocityLimit(robot.model, slow)]
    row = counting_row(RowQP(robot, limits=limits))
    return problem._replace(row=row), np.vstack([q0, q_goal - 0.05]), row


def test_the_polish_reaches_the_goal_within_the_steps_and_counts_its_solves(counting_row):
    robot = sq.robots.panda()
    problem, rows, row = _off_goal(robot, counting_row)
    out = polish_goal(problem, rows)
    e = pose_error(robot.fk(out[-1]), problem.T_goal)
    assert np.linalg.norm(e[:3]) <= problem.tolerance.final.position
    assert np.linalg.norm(e[3:]) <= problem.tolerance.final.orientation
    assert np.array_equal(out[0], rows[0])
    assert np.all(np.abs(np.diff(out, axis=0)) <= problem.step + 1e-12)
    assert np.all(out >= problem.lower) and np.all(out <= problem.upper)
    assert row.solves >= 1


def test_the_users_limits_bound_every_polished_row(counting_row):
    robot = sq.robots.panda()
    cap = 0.002  # the first joint may move this much a row (it must make up 0.05)
    problem, rows, _ = _off_goal(robot, counting_row, {robot.names[0]: cap})
    out = polish_goal(problem, rows, max_rows=60)
    assert len(out) > 3  # rows were appended: one row could not get there
    assert np.all(np.abs(np.diff(out[1:, 0])) <= cap + 1e-9)
    free = polish_goal(_off_goal(robot, counting_row)[0], rows)
    assert np.abs(np.diff(free[1:, 0])).max() > 2 * cap  # without the limit the joint moves more
