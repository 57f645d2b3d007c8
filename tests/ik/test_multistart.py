"""Tests for sclerp_qp.ik: solutions reach the goal by FK and stay inside the limits."""

import numpy as np
import pytest

from sclerp_qp import robots
from sclerp_qp.geometry.so3 import rotation_angle
from sclerp_qp.ik import multistart
from sclerp_qp.ik.multistart import find_goal_configurations, goal_configurations, pose_ik


def _errors(robot, q, T_goal):
    T = robot.fk(q)
    return np.linalg.norm(T[:3, 3] - T_goal[:3, 3]), rotation_angle(T[:3, :3].T @ T_goal[:3, :3])


@pytest.mark.parametrize("name", ["baxter", "panda", "ur5e", "scara"])
def test_pose_ik_reaches_a_reachable_goal_inside_limits(name):
    robot = robots.get(name)
    rng = np.random.default_rng(2)
    q_goal = rng.uniform(robot.lower, robot.upper)
    T_goal = robot.fk(q_goal)
    q_init = np.clip(q_goal + rng.uniform(-0.3, 0.3, robot.n), robot.lower, robot.upper)
    sol = pose_ik(robot, T_goal, q_init)
    ep, ew = _errors(robot, sol.q, T_goal)
    assert ep <= 1e-5 and ew <= 1e-4
    np.testing.assert_allclose([sol.position_error, sol.orientation_error], [ep, ew], atol=1e-12)
    assert np.all(sol.q >= robot.lower) and np.all(sol.q <= robot.upper)


def test_goal_configurations_are_distinct_solutions():
    robot = robots.panda()
    rng = np.random.default_rng(4)
    T_goal = robot.fk(rng.uniform(robot.lower, robot.upper))
    seeds = [np.clip(np.zeros(7), robot.lower, robot.upper)]
    sols, closest = goal_configurations(robot, T_goal, seeds, 10, rng, 1e-4, 1e-3, enough=3)
    assert 1 <= len(sols) <= 3
    for s in sols:
        ep, ew = _errors(robot, s.q, T_goal)
        assert ep <= 1e-4 and ew <= 1e-3
        assert np.all(s.q >= robot.lower) and np.all(s.q <= robot.upper)
    for i, a in enumerate(sols):
        for b in sols[i + 1 :]:
            assert np.abs(a.q - b.q).max() >= 1e-3
    assert closest.position_error <= min(s.position_error for s in sols) + 1e-15


def test_goal_beyond_reach_has_no_solution_and_a_closest_attempt():
    robot = robots.baxter()
    T_goal = np.eye(4)
    T_goal[:3, 3] = [3.0, 0.0, 0.2]
    rng = np.random.default_rng(0)
    sols, closest = goal_configurations(robot, T_goal, [np.zeros(7)], 3, rng, 1e-4, 1e-3)
    assert sols == []
    reach = np.linalg.norm(robot.fk(closest.q)[:3, 3] - T_goal[:3, 3])
    assert closest.position_error == pytest.approx(reach, abs=1e-12)
    assert closest.position_error > 1.5


def test_without_limits_reaches_what_the_limits_forbid():
    robot = robots.scara()
    quill = robot.names.index("quill")
    q = np.array([0.3, 0.4, 0.0, 0.2])
    q[quill] = robot.upper[quill] + 0.05
    T_goal = robot.fk(q)
    start = np.array([0.3, 0.4, 0.1, 0.2])
    inside = pose_ik(robot, T_goal, start)
    free = pose_ik(robot, T_goal, start, within_limits=False)
    assert inside.position_error > 0.04
    assert free.reaches(1e-5, 1e-4)
    assert free.q[quill] > robot.upper[quill]


# A Baxter goal configuration with three joints on their limits (s1 at its lower, w0 at its lower,
# w1 at its upper): the 116 row-QP starts of stages 1-3 missed it; the batched stage finds it.
PRESSED_START = [0.7873975830047666, 0.5317887518004025, -1.496875522158594, 0.19765991521852133,
                 0.5270122298227129, 0.25801224381491195, -0.12652230787159668]  # fmt: skip
PRESSED_GOAL = [-0.7149262796773925, -2.147, -1.6643075273875862, 0.07569791840029909, -3.059,
                2.094, -2.120392638022717]  # fmt: skip


def test_a_goal_pressed_against_three_limits_is_found_inside_the_limits():
    robot = robots.baxter()
    q_goal = np.array(PRESSED_GOAL)
    assert np.all(q_goal >= robot.lower) and np.all(q_goal <= robot.upper)
    T_goal = robot.fk(q_goal)
    rng = np.random.default_rng(88)
    search = find_goal_configurations(robot, T_goal, [np.array(PRESSED_START)], 12, rng, 1e-4, 1e-3)
    assert search.solutions
    for s in search.solutions:
        ep, ew = _errors(robot, s.q, T_goal)
        assert ep <= 1e-4 and ew <= 1e-3
        assert np.all(s.q >= robot.lower) and np.all(s.q <= robot.upper)


def test_an_unreachable_verdict_counts_the_batched_starts_too():
    robot = robots.baxter()
    T_goal = np.eye(4)
    T_goal[:3, 3] = [3.0, 0.0, 0.2]
    rng = np.random.default_rng(0)
    search = find_goal_configurations(robot, T_goal, [np.zeros(7)], 12, rng, 1e-4, 1e-3)
    assert search.solutions == []
    assert search.starts >= 1 + 12 + 64 + 4 + multistart.BATCH_DRAWS
    reach = np.linalg.norm(robot.fk(search.closest.q)[:3, 3] - T_goal[:3, 3])
    assert search.closest.position_error == pytest.approx(reach, abs=1e-12)
