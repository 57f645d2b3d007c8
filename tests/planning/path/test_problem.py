"""Tests for sclerp_qp.planning.path.problem: the path problem and the optimiser's options."""

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.errors import InvalidInputError
from sclerp_qp.geometry.se3 import pose_error
from sclerp_qp.planning import path as po


def test_the_problem_keeps_the_limits_a_hair_inside_and_scales_the_step_by_speed():
    robot = sq.robots.get("baxter")
    q = np.zeros(robot.n)
    problem = po.path_problem(robot, q, robot.fk(q + 0.2), max_step=0.1)
    assert np.all(problem.lower > robot.lower) and np.all(problem.upper < robot.upper)
    v = np.asarray(robot.velocity_limits)
    assert np.allclose(problem.step, 0.1 * v / v.max())
    assert np.allclose(problem.motion.at(0.0), robot.fk(q), atol=1e-12)


def test_reaches_is_judged_by_forward_kinematics_against_both_tolerances():
    robot = sq.robots.get("ur5e")
    q_goal = np.full(robot.n, 0.3)
    problem = po.path_problem(robot, np.zeros(robot.n), robot.fk(q_goal))
    assert problem.reaches(q_goal)
    near = q_goal.copy()
    near[-1] += 2e-3  # the last joint turns the hand about its axis: orientation only
    e = pose_error(robot.fk(near), problem.T_goal)
    assert np.linalg.norm(e[3:]) > problem.orientation_tolerance
    assert not problem.reaches(near)


def test_bad_problem_and_options_are_named():
    robot = sq.robots.get("ur5e")
    q = np.zeros(robot.n)
    with pytest.raises(InvalidInputError, match="max_step"):
        po.path_problem(robot, q, robot.fk(q), max_step=0.0)
    with pytest.raises(InvalidInputError, match="keep"):
        po.OptimizerOptions(keep=0)
    with pytest.raises(InvalidInputError, match="solver"):
        po.OptimizerOptions(solver="gurobi")


def test_the_position_pass_option_must_be_a_bool():
    with pytest.raises(InvalidInputError, match="position_pass must be True or False, got 1"):
        sq.OptimizerOptions(position_pass=1)


def test_the_optimiser_effort_is_bounded_by_documented_maxima():
    from sclerp_qp.planning.path.problem import MAX_SQP_ITERATIONS, MAX_WAYPOINTS

    assert sq.OptimizerOptions(waypoints=MAX_WAYPOINTS).waypoints == MAX_WAYPOINTS
    with pytest.raises(InvalidInputError, match=r"waypoints must be an integer in \[1, 1000\]"):
        sq.OptimizerOptions(waypoints=10**9)  # 24 GB before this bound
    for name in ("iterations", "screen_iterations"):
        with pytest.raises(InvalidInputError, match=rf"{name} must be an integer in \[0, 1000\]"):
            sq.OptimizerOptions(**{name: MAX_SQP_ITERATIONS + 1})
