"""Shared set-up of the whole-path optimiser's tests: a blocked Panda move and its starts."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pytest
from numpy.typing import NDArray

import sclerp_qp as sq
from sclerp_qp.apps.bench.cases import Case, make_cases
from sclerp_qp.geometry.se3 import pose_error
from sclerp_qp.ik.multistart import goal_configurations
from sclerp_qp.planning import path as po
from sclerp_qp.planning.context import PlanContext
from sclerp_qp.planning.evaluate import combined_screw_deviation, screw_deviation
from sclerp_qp.planning.options import PlanOptions
from sclerp_qp.planning.tracker import track


class Blocked(NamedTuple):
    """A move whose screw the limits block, its path problem, goal configurations and starts."""

    robot: sq.Robot
    case: Case
    problem: po.PathProblem
    goals: list[NDArray]
    initial: list[NDArray]


def blocked_move(robot: sq.Robot, q_start: NDArray, T_goal: NDArray, case=None) -> Blocked:
    """The planner's starts for ``q_start -> T_goal``: the tracker's rows, 12-start goal IK."""
    ctx = PlanContext.of(robot, PlanOptions())
    problem = po.path_problem(robot, q_start, T_goal)
    first = track(ctx, q_start, robot.fk(q_start), T_goal)
    seeds = [first.rows[-1], q_start]
    solutions, _ = goal_configurations(
        robot, T_goal, seeds, 12, np.random.default_rng(0), 1e-4, 1e-3, "daqp"
    )
    goals = [s.q for s in sorted(solutions, key=lambda s: float(np.abs(s.q - q_start).max()))]

    def track_rows(q0, T_from, T_to):
        return track(ctx, q0, T_from, T_to).rows

    initial = po.initial_paths(problem, q_start, goals, first.rows, track_rows)
    return Blocked(robot, case, problem, goals, initial)


@pytest.fixture(scope="session")
def panda_blocked() -> Blocked:
    """Panda's first global case: the screw is blocked and the blend repair leaves it far."""
    robot = sq.robots.get("panda")
    case = make_cases(robot, "panda", "global", 1)[0]
    return blocked_move(robot, case.q_start, case.T_goal, case)


@pytest.fixture(scope="session")
def make_blocked():
    """:func:`blocked_move`, for a test's own move."""
    return blocked_move


def check_path(robot: sq.Robot, problem: po.PathProblem, q_start: NDArray, out) -> None:
    """``out`` starts at ``q_start``, keeps the limits and steps, reaches the goal, and its
    figures are those recomputed by MuJoCo's FK."""
    rows = out.rows
    assert np.array_equal(rows[0], q_start)
    assert np.all(rows >= problem.lower) and np.all(rows <= problem.upper)
    assert np.all(rows >= robot.lower) and np.all(rows <= robot.upper)
    assert np.all(np.abs(np.diff(rows, axis=0)) <= problem.step + 1e-12)
    e = pose_error(robot.fk(rows[-1]), problem.T_goal)
    assert out.reached
    assert np.linalg.norm(e[:3]) <= problem.position_tolerance
    assert np.linalg.norm(e[3:]) <= problem.orientation_tolerance
    poses = np.stack([robot.fk(q) for q in rows])
    T_start = robot.fk(q_start)
    assert out.deviation == pytest.approx(
        combined_screw_deviation(poses, T_start, problem.T_goal), rel=1e-9
    )
    dp, dr = screw_deviation(poses, T_start, problem.T_goal)
    assert out.deviation_position == pytest.approx(dp, rel=1e-9)
    assert out.deviation_orientation == pytest.approx(dr, rel=1e-9)


@pytest.fixture(scope="session")
def path_checker():
    """:func:`check_path`."""
    return check_path
