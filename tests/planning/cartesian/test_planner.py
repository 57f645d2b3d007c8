"""plan_path: every waypoint by FK, the waypoint steps, limits and clearance on every returned
path, and honest failures (the waypoint and why)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.apps.torm import torm_problem
from sclerp_qp.errors import InvalidConfigurationError, InvalidInputError, UnknownChoiceError
from sclerp_qp.ik.collision import ObstacleAvoidance
from sclerp_qp.planning.cartesian.validity import path_validity

Q0 = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.0])


@pytest.fixture(scope="module")
def panda() -> sq.Robot:
    return sq.robots.panda()


def _line(robot, count=10, step=0.02, axis=0):
    T0 = robot.fk(Q0)
    out = []
    for k in range(count):
        T = T0.copy()
        T[axis, 3] += step * k
        out.append(T)
    return out


def _turn(robot, degrees: float):
    """The hand turning about its own z axis (the Panda's joint 7) by ``degrees``, 5° a
    waypoint."""
    T0 = robot.fk(Q0)
    poses = []
    for a in np.radians(np.linspace(0.0, degrees, int(degrees) // 5 + 1)):
        R = np.eye(4)
        R[:2, :2] = [[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]
        poses.append(T0 @ R)
    return poses


def _check(robot, result, poses, clearance=None, obstacles=()):
    """Every property of a successful path, recomputed here."""
    assert result.success, result.message
    W = result.q[result.waypoint_index]
    index = result.waypoint_index
    assert np.all(np.diff(index) > 0) and index[-1] == result.rows - 1
    for q, T in zip(W, poses, strict=True):
        F = robot.fk(q)
        assert np.linalg.norm(F[:3, 3] - T[:3, 3]) <= 1e-4
        cos = 0.5 * (np.trace(F[:3, :3].T @ T[:3, :3]) - 1.0)
        assert math.acos(min(1.0, cos)) <= 1e-3
    assert np.abs(np.diff(W, axis=0)).max() <= result.max_waypoint_step + 1e-12
    assert np.all(result.q >= robot.lower) and np.all(result.q <= robot.upper)
    assert np.abs(np.diff(result.q, axis=0)).max() <= 0.1 + 1e-12  # max_step
    if obstacles:
        avoid = ObstacleAvoidance(robot, obstacles, clearance)
        worst = min(min(avoid.distances(q)).distance for q in result.q)
        assert worst >= clearance - 1e-4


def test_a_line_reaches_every_waypoint(panda):
    poses = _line(panda)
    _check(panda, sq.plan_path(panda, poses), poses)


def test_a_given_start_begins_with_a_screw_move(panda):
    poses = _line(panda)
    q_start = Q0 + 0.2
    result = sq.plan_path(panda, poses, q_start)
    _check(panda, result, poses)
    assert np.array_equal(result.q[0], q_start)
    assert result.start is not None and result.start.success
    assert result.waypoint_index[0] == result.start.rows - 1


def test_the_free_start_keeps_the_waypoint_steps_where_greedy_segments_jump(panda):
    # turning the hand 200° about joint 7's axis: the greedy start (joint 7 at 0) runs joint 7
    # into its limit, so segment-by-segment planning jumps; the free start picks joint 7 low
    poses = _turn(panda, 200.0)
    result = sq.plan_path(panda, poses)
    _check(panda, result, poses)
    greedy = sq.plan_sequence(panda, Q0, poses[1:])
    ends = np.array([Q0] + [r.q_final for r in greedy])
    assert np.abs(np.diff(ends, axis=0)).max() > math.radians(7.0)
    assert result.waypoint_q[0, 6] < Q0[6] - 0.5


def test_an_unreachable_waypoint_is_named(panda):
    poses = _line(panda)
    poses[6] = poses[6].copy()
    poses[6][:3, 3] += [2.0, 0.0, 0.0]
    result = sq.plan_path(panda, poses)
    assert not result.success and result.status is sq.Status.UNREACHABLE
    assert result.failure.waypoint == 6 and result.failure.reason is sq.FailureReason.UNREACHABLE
    assert "waypoint 6" in result.message
    assert result.position_errors[6] > 1.0  # the account by FK shows it too


def test_a_forced_reconfiguration_is_reported_with_its_size(panda):
    bound = 0.002
    poses = _line(panda)
    result = sq.plan_path(panda, poses, max_waypoint_step=bound)
    failure = result.failure
    assert not result.success and result.status is sq.Status.STUCK
    assert failure.reason is sq.FailureReason.RECONFIGURATION and failure.waypoint == 1
    # the smallest move found exceeds the bound and is no larger than the path's own move there
    path_move = np.abs(result.waypoint_q[1] - result.waypoint_q[0]).max()
    assert bound < failure.reconfiguration <= path_move + 1e-12
    assert failure.joint in panda.names


def test_obstacles_are_kept_on_the_rows_between_waypoints(panda):
    poses = _line(panda, count=6, step=0.08, axis=1)
    T0 = poses[0]
    ball = sq.Sphere((T0[0, 3] - 0.25, T0[1, 3] + 0.2, T0[2, 3] + 0.1), 0.06)
    result = sq.plan_path(panda, poses, obstacles=[ball], max_waypoint_step=0.5)
    assert result.rows > len(poses)  # rows between the waypoints
    _check(panda, result, poses, clearance=0.01, obstacles=[ball])
    assert result.min_clearance >= 0.01 - 1e-4 and result.closest_pair is not None


def test_torm_1cube_is_valid_by_cppflows_criteria(torm_panda, one_cube):
    result = sq.plan_path(torm_panda, one_cube.poses, obstacles=one_cube.obstacles, clearance=0.0)
    _check(torm_panda, result, one_cube.poses, clearance=0.0, obstacles=one_cube.obstacles)
    validity = path_validity(torm_panda, result.waypoint_q, one_cube.poses, one_cube.obstacles)
    assert validity.valid, validity.failed()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["2cubes", "flappy_bird"])
def test_the_other_torm_problems_are_valid(torm_panda, name):
    problem = torm_problem(name)
    result = sq.plan_path(torm_panda, problem.poses, obstacles=problem.obstacles, clearance=0.0)
    _check(torm_panda, result, problem.poses, clearance=0.0, obstacles=problem.obstacles)
    assert path_validity(torm_panda, result.waypoint_q, problem.poses, problem.obstacles).valid


def test_a_failure_is_never_a_success_at_the_default_clearance(torm_panda, one_cube):
    poses = one_cube.poses[150:]
    result = sq.plan_path(torm_panda, poses, obstacles=one_cube.obstacles)
    validity = path_validity(torm_panda, result.waypoint_q, poses, one_cube.obstacles)
    if result.success:
        assert result.min_self_clearance >= 0.01 - 1e-4 and validity.valid
    else:
        assert result.failure is not None
        assert f"waypoint {result.failure.waypoint}" in result.message


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"max_waypoint_step": 0.0}, InvalidInputError, "max_waypoint_step"),
        ({"max_waypoint_step": "7"}, InvalidInputError, "max_waypoint_step"),
        ({"beta_": 1.0}, UnknownChoiceError, "option"),
        ({"tasks": [object()]}, InvalidInputError, "tasks"),
        ({"position_tolerance": -1.0}, InvalidInputError, "position_tolerance"),
    ],
)
def test_bad_options(panda, kwargs, error, match):
    with pytest.raises(error, match=match):
        sq.plan_path(panda, _line(panda, count=3), **kwargs)


def test_bad_poses_and_starts(panda):
    with pytest.raises(sq.InvalidTransformError):
        sq.plan_path(panda, np.eye(3))
    with pytest.raises(InvalidConfigurationError, match="joint4"):
        sq.plan_path(panda, _line(panda, count=3), np.zeros(7))  # joint 4 above -0.0698


def test_the_whole_path_is_timed_through_its_waypoints(panda):
    poses = _line(panda, count=8)
    result = sq.plan_path(panda, poses)
    traj = sq.time_parameterize(panda, result)
    assert traj.duration > 0.0 and not traj.stops  # through the waypoints, no stop at each
    assert np.allclose(traj.q[0], result.q[0]) and np.allclose(traj.q[-1], result.q[-1])


def test_the_links_are_kept_apart_without_obstacles():
    # a UR5e square whose placement starts in self-collision (the bundled arm's capsules): the
    # free start must choose configurations whose links are apart, or fail saying so
    from sclerp_qp.apps.bench.cartesian import SEED
    from sclerp_qp.apps.bench.cartesian_paths import placement

    robot = sq.robots.ur5e()
    q_c, poses = placement(robot, "ur5e", "square", 0, SEED)
    assert not path_validity(robot, [q_c], poses[:1])["self_collision"].holds
    result = sq.plan_path(robot, poses)
    assert result.min_self_clearance is not None and result.clearance == 0.0
    validity = path_validity(robot, result.waypoint_q, poses)
    if result.success:
        assert validity.valid and result.min_self_clearance >= -1e-4
    else:
        assert result.failure is not None


def test_max_deviation_holds_on_the_start_move_of_a_path(panda):
    """A start whose screw move to the first waypoint only blend repairs, 108 mm off the screw."""
    from sclerp_qp.apps.bench.plan import make_cases

    case = make_cases(panda, "panda", "global", 1)[0]
    poses = []
    for k in range(4):
        T = case.T_goal.copy()
        T[2, 3] += 0.01 * k
        poses.append(T)
    free = sq.plan_path(panda, poses, case.q_start, repairs=("blend",))
    assert free.success and free.start.max_deviation_position > 0.05
    res = sq.plan_path(panda, poses, case.q_start, repairs=("blend",), max_deviation=(0.01, 0.1))
    assert res.status is sq.Status.DEVIATION_EXCEEDED and not res.success
    assert res.start.status is sq.Status.DEVIATION_EXCEEDED
    assert np.array_equal(res.q, free.q)  # the same rows, honestly labelled
    assert "beyond max_deviation = (10.00 mm, 0.100 rad)" in res.message
