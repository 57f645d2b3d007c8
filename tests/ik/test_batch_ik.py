"""Tests for sclerp_qp.ik.batch_ik: what it calls reached is reached by robot.fk, inside limits."""

from __future__ import annotations

import numpy as np
import pytest

from sclerp_qp import robots
from sclerp_qp.geometry.so3 import rotation_angle
from sclerp_qp.ik.batch_ik import batch_ik
from sclerp_qp.robot.poe import poe_chain


def _fk_errors(robot, Q, T_goals):
    out = []
    for q, T_goal in zip(Q, T_goals, strict=True):
        T = robot.fk(q)
        out.append(
            (
                np.linalg.norm(T[:3, 3] - T_goal[:3, 3]),
                rotation_angle(T[:3, :3].T @ T_goal[:3, :3]),
            )
        )
    return np.array(out)


@pytest.mark.parametrize("name", ["baxter", "panda", "ur5e", "scara"])
def test_reachable_goals_from_nearby_starts_are_reached_by_fk_inside_limits(name):
    robot = robots.get(name)
    chain = poe_chain(robot)
    rng = np.random.default_rng(2)
    Q_goal = rng.uniform(robot.lower, robot.upper, (12, robot.n))
    Q_goal[0] = robot.upper  # a goal with every joint at its bound
    T_goals = np.array([robot.fk(q) for q in Q_goal])
    starts = Q_goal + rng.uniform(-0.3, 0.3, Q_goal.shape)
    res = batch_ik(robot, chain, T_goals, starts)
    assert res.reaches(1e-5, 1e-4).all()
    assert np.all(res.q >= robot.lower) and np.all(res.q <= robot.upper)
    np.testing.assert_allclose(
        np.stack([res.position_error, res.orientation_error], 1),
        _fk_errors(robot, res.q, T_goals),
        atol=1e-12,
    )


def test_what_it_reports_is_what_fk_gives_also_for_unreachable_goals():
    robot = robots.panda()
    chain = poe_chain(robot)
    rng = np.random.default_rng(5)
    T_goals = np.array([robot.fk(q) for q in rng.uniform(robot.lower, robot.upper, (6, 7))])
    T_goals[:3, 0, 3] += 1.5  # out of the arm's reach
    starts = rng.uniform(robot.lower, robot.upper, (6, 7))
    for closest in (False, True):
        res = batch_ik(robot, chain, T_goals, starts, closest=closest)
        assert not res.reaches(1e-4, 1e-3)[:3].any()
        assert np.all(res.q >= robot.lower) and np.all(res.q <= robot.upper)
        errors = _fk_errors(robot, res.q, T_goals)
        np.testing.assert_allclose(res.position_error, errors[:, 0], atol=1e-12)
        np.testing.assert_allclose(res.orientation_error, errors[:, 1], atol=1e-12)
        # the best iterate is kept: never farther than the start (clipped into the limits)
        start_errors = _fk_errors(robot, np.clip(starts, robot.lower, robot.upper), T_goals)
        assert np.all(res.error <= start_errors[:, 0] + 0.1 * start_errors[:, 1] + 1e-12)


def test_a_group_stops_at_its_first_solution_and_others_run_on():
    robot = robots.ur5e()
    chain = poe_chain(robot)
    rng = np.random.default_rng(8)
    q_goal = rng.uniform(-2.0, 2.0, (2, 6))
    T_goals = np.array([robot.fk(q_goal[0])] * 5 + [robot.fk(q_goal[1])] * 5)
    starts = np.concatenate([q_goal[:1] + 0.05, rng.uniform(-6, 6, (4, 6)), q_goal[1:] + 0.1])
    starts = np.concatenate([starts, rng.uniform(-6, 6, (4, 6))])
    groups = np.repeat([0, 1], 5)
    res = batch_ik(robot, chain, T_goals, starts, groups=groups)
    hits = res.reaches(1e-5, 1e-4)
    assert hits[0] and hits[5]  # the near starts of both goals


@pytest.mark.parametrize("name", ["panda", "scara"])
def test_without_recheck_the_chains_errors_are_mujocos(name):
    robot = robots.get(name)
    chain = poe_chain(robot)
    rng = np.random.default_rng(3)
    T_goals = np.array([robot.fk(q) for q in rng.uniform(robot.lower, robot.upper, (8, robot.n))])
    starts = rng.uniform(robot.lower, robot.upper, (8, robot.n))  # many end unreached
    a = batch_ik(robot, chain, T_goals, starts, max_iterations=20)
    b = batch_ik(robot, chain, T_goals, starts, max_iterations=20, recheck=False)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_allclose(a.position_error, b.position_error, atol=1e-9)
    np.testing.assert_allclose(a.orientation_error, b.orientation_error, atol=1e-8)
