"""Tests for sclerp_qp.planning.path.starts: the optimiser's initial paths, checked by FK."""

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.errors import InvalidInputError
from sclerp_qp.geometry.se3 import pose_error
from sclerp_qp.planning import path as po


def test_initial_paths_run_from_the_start_to_a_goal_configuration_within_the_steps(
    panda_blocked,
):
    robot, case, problem, goals, initial = panda_blocked
    # A partial path + line; a line, a backward track and a meet per goal configuration; two
    # soft-screw paths for each of the first two.
    assert len(initial) == 1 + 3 * len(goals) + 2 * min(2, len(goals))
    lines = [initial[0], *initial[1 : 1 + len(goals)]]
    assert all(any(np.array_equal(rows[-1], g) for g in goals) for rows in lines)
    for rows in initial:
        assert np.array_equal(rows[0], case.q_start)
        assert np.all(np.abs(np.diff(rows, axis=0)) <= problem.step + 1e-12)
        assert np.all(rows >= robot.lower) and np.all(rows <= robot.upper)
        e = pose_error(robot.fk(rows[-1]), case.T_goal)
        assert np.linalg.norm(e[:3]) < 1e-4 and np.linalg.norm(e[3:]) < 1e-3


def test_initial_paths_need_a_goal_configuration():
    robot = sq.robots.get("ur5e")
    q = np.zeros(robot.n)
    problem = po.path_problem(robot, q, robot.fk(q + 0.3))
    with pytest.raises(InvalidInputError, match="at least one goal configuration"):
        po.initial_paths(problem, q, [], None, None)
