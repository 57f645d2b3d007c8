"""Tests for sclerp_qp.planning.path.optimize: every figure recomputed by forward kinematics."""

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.apps.bench.cases import make_cases
from sclerp_qp.errors import InvalidInputError
from sclerp_qp.geometry.se3 import pose_error
from sclerp_qp.planning import path as po
from sclerp_qp.planning.context import PlanContext
from sclerp_qp.planning.evaluate import combined_screw_deviation, screw_deviation
from sclerp_qp.planning.options import PlanOptions
from sclerp_qp.planning.tracker import track

ROW_REPAIRS = ("null_space", "damped", "blend", "joint_space")
"""The row-by-row repairs alone (the planner before the path repair)."""


@pytest.fixture(scope="module")
def panda_optimised(panda_blocked):
    b = panda_blocked
    return po.optimize_path(b.problem, b.case.q_start, b.initial)


def test_a_global_path_keeps_the_limits_and_steps_and_reaches_the_goal(
    panda_blocked, panda_optimised, path_checker
):
    b = panda_blocked
    assert panda_optimised is not None
    path_checker(b.robot, b.problem, b.case.q_start, panda_optimised)


def test_a_global_path_stays_far_closer_to_the_screw_than_the_blend_repair(
    panda_blocked, panda_optimised
):
    robot, case, out = panda_blocked.robot, panda_blocked.case, panda_optimised
    today = sq.plan(robot, case.q_start, case.T_goal, repairs=ROW_REPAIRS)
    assert today.repair == "blend" and today.max_deviation_position > 0.05
    today_combined = combined_screw_deviation(today.poses, today.T_start, case.T_goal)
    assert out.deviation_position < 0.5 * today.max_deviation_position
    assert out.deviation < 0.5 * today_combined


def test_a_screw_through_the_unreachable_core_still_gives_a_path_to_the_goal(
    make_blocked, path_checker
):
    # The SCARA's hand cannot come nearer its base axis than |a1 + a2 e^(i 2.5)| = 0.21 m; a pure
    # translation through the axis must leave the screw by about that much.
    robot = sq.robots.get("scara")
    q_start = np.array([-0.9, 1.8, 0.05, 0.3])
    T_start = robot.fk(q_start)
    T_goal = T_start.copy()
    T_goal[:2, 3] = -T_start[:2, 3]
    b = make_blocked(robot, q_start, T_goal)
    out = po.optimize_path(b.problem, q_start, b.initial)
    assert out is not None
    path_checker(robot, b.problem, q_start, out)
    assert 0.15 < out.deviation_position < 0.5


def test_extra_rows_are_honoured_on_every_step(path_checker):
    robot = sq.robots.get("panda")
    q_start = np.array([-1.2, 0.2, 0.0, -1.8, 0.0, 1.6, 0.5])
    q_goal = np.array([0.6, 0.3, 0.2, -1.5, 0.3, 1.9, 0.8])
    T_goal = robot.fk(q_goal)
    cap = 0.015  # joint 0 may advance at most this much a row (it must travel 1.8 rad)
    G = np.zeros((1, robot.n))
    G[0, 0] = 1.0

    def rows(q, dq):
        return G, np.array([cap])

    problem = po.path_problem(robot, q_start, T_goal, row_constraints=rows)
    initial = po.initial_paths(problem, q_start, [q_goal], None, None)
    assert np.max(np.diff(initial[0][:, 0])) > cap  # the joint line breaks the row
    out = po.optimize_path(problem, q_start, initial)
    assert out is not None
    path_checker(robot, problem, q_start, out)
    assert np.all(np.diff(out.rows[:, 0]) <= cap + 1e-12)


def test_bad_initial_paths_are_named():
    robot = sq.robots.get("ur5e")
    q = np.zeros(robot.n)
    problem = po.path_problem(robot, q, robot.fk(q + 0.3))
    with pytest.raises(InvalidInputError, match="at least one initial path"):
        po.optimize_path(problem, q, [])
    with pytest.raises(InvalidInputError, match="starting at q_start"):
        po.optimize_path(problem, q, [np.ones((3, robot.n))])


def _figures(robot, case, rows):
    """(position, combined) deviation of ``rows`` by FK; the rows checked inside the limits."""
    assert np.all(rows >= robot.lower) and np.all(rows <= robot.upper)
    assert np.max(np.abs(np.diff(rows, axis=0))) <= 0.1 + 1e-12
    e = pose_error(robot.fk(rows[-1]), case.T_goal)
    assert np.linalg.norm(e[:3]) <= 1e-4 and np.linalg.norm(e[3:]) <= 1e-3
    poses = np.stack([robot.fk(q) for q in rows])
    T_start = robot.fk(case.q_start)
    return (
        screw_deviation(poses, T_start, case.T_goal)[0],
        combined_screw_deviation(poses, T_start, case.T_goal),
    )


@pytest.mark.slow
def test_the_position_pass_takes_the_slack_out_of_a_forced_orientation_detour(baxter):
    # Baxter's global case 70: the wrist must unwind (~3 rad off the screw's orientation, about
    # 0.3 m-eq either way); with the combined measure alone the rows stray 169 mm in position.
    case = make_cases(baxter, "baxter", "global", 71)[70]
    off = sq.plan(
        baxter, case.q_start, case.T_goal, path_optimizer=sq.OptimizerOptions(position_pass=False)
    )
    on = sq.plan(baxter, case.q_start, case.T_goal)
    assert on.repair is sq.Repair.PATH and off.repair is sq.Repair.PATH
    p_off, c_off = _figures(baxter, case, off.q)
    p_on, c_on = _figures(baxter, case, on.q)
    assert p_off > 0.1 and p_on < 0.2 * p_off
    assert c_on <= min(c_off + (p_off - p_on), (1 + po.POSITION_PASS_SLACK) * c_off) + 1e-12


def test_the_position_pass_keeps_a_path_on_the_screw_in_position():
    robot = sq.robots.panda()
    case = make_cases(robot, "panda", "local", 1)[0]
    rows = np.array(
        track(
            PlanContext.of(robot, PlanOptions()), case.q_start, robot.fk(case.q_start), case.T_goal
        ).rows
    )
    problem = po.path_problem(robot, case.q_start, case.T_goal)
    p, c = _figures(robot, case, rows)
    assert p <= 2 * problem.position_tolerance
    path = po.OptimizedPath(rows, True, c, np.nan, np.nan, 0, 0)
    kept = po.tighten_position(problem, case.q_start, path, [rows])
    assert kept.rows is rows and kept.deviation_position == pytest.approx(p, rel=1e-12)


def test_the_position_pass_never_exceeds_its_ceiling(baxter):
    case = make_cases(baxter, "baxter", "global", 71)[70]
    problem = po.path_problem(baxter, case.q_start, case.T_goal)
    first = sq.plan(
        baxter, case.q_start, case.T_goal, path_optimizer=sq.OptimizerOptions(position_pass=False)
    )
    rows = np.asarray(first.q)
    c1 = _figures(baxter, case, rows)[1]
    path = po.OptimizedPath(rows, True, c1, np.nan, np.nan, 0, 0)
    kept = po.tighten_position(problem, case.q_start, path, [rows], ceiling=c1)
    assert _figures(baxter, case, kept.rows)[1] <= c1 + 1e-12
