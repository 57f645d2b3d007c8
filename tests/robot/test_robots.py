"""Tests of sclerp_qp.robots: each bundled arm against numbers typed in here from the sources."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sclerp_qp import robots
from sclerp_qp.errors import UnknownChoiceError

C = math.cos(math.pi / 4)
L1, L2, L3, L4, L5, L6, L8 = 0.27035, 0.069, 0.36435, 0.069, 0.37429, 0.010, 0.229525
L = L2 + L3 + L5 + L8


def _exp(w, v, theta):
    """exp([S] θ), Rodrigues for |ω| = 1, a translation for ω = 0."""
    T = np.eye(4)
    w, v = np.asarray(w, float), np.asarray(v, float)
    if not w.any():
        T[:3, 3] = v * theta
        return T
    W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    T[:3, :3] = np.eye(3) + math.sin(theta) * W + (1 - math.cos(theta)) * W @ W
    T[:3, 3] = (
        np.eye(3) * theta + (1 - math.cos(theta)) * W + (theta - math.sin(theta)) * W @ W
    ) @ v
    return T


def poe(axes, points, types, home, q):
    T = np.eye(4)
    for w, p, kind, th in zip(axes, points, types, q, strict=True):
        if kind == "revolute":
            T = T @ _exp(w, -np.cross(w, p), th)
        else:
            T = T @ _exp((0, 0, 0), w, th)
    return T @ home


def _pose(R, p):
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


# The docs/design.md table (seed paper lengths, Baxter URDF limits and speeds).
BAXTER_AXES = [(0, 0, 1), (-C, C, 0), (C, C, 0), (-C, C, 0), (C, C, 0), (-C, C, 0), (C, C, 0)]
BAXTER_POINTS = [
    (0, 0, 0),
    (L2 * C, L2 * C, L1),
    (0, 0, L1),
    ((L2 + L3) * C, (L2 + L3) * C, L1 - L4),
    ((L2 + L3) * C, (L2 + L3) * C, L1 - L4),
    ((L2 + L3 + L5) * C, (L2 + L3 + L5) * C, L1 - L4 - L6),
    ((L2 + L3 + L5) * C, (L2 + L3 + L5) * C, L1 - L4 - L6),
]
BAXTER_HOME = _pose([[C, C, 0], [-C, C, 0], [0, 0, 1]], (L * C, L * C, L1 - L4 - L6))

SCARA_AXES = [(0, 0, 1), (0, 0, 1), (0, 0, -1), (0, 0, -1)]
SCARA_POINTS = [(0, 0, 0), (0.35, 0, 0), (0, 0, 0), (0.65, 0, 0)]
SCARA_TYPES = ("revolute", "revolute", "prismatic", "revolute")
SCARA_HOME = _pose(np.diag([1.0, -1.0, -1.0]), (0.65, 0.0, 0.25))


def _standard(a, alpha, d, theta):
    ct, s, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [[ct, -s * ca, s * sa, a * ct], [s, ct * ca, -ct * sa, a * s], [0, sa, ca, d], [0, 0, 0, 1]]
    )


def _modified(a, alpha, d, theta):
    ct, s, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -s, 0, a],
            [s * ca, ct * ca, -sa, -sa * d],
            [s * sa, ct * sa, ca, ca * d],
            [0, 0, 0, 1],
        ]
    )


def ur5e_fk(q):
    """Universal Robots' UR5e DH table, standard convention."""
    d = [0.1625, 0, 0, 0.1333, 0.0997, 0.0996]
    a = [0, -0.425, -0.3922, 0, 0, 0]
    alpha = [math.pi / 2, 0, 0, math.pi / 2, -math.pi / 2, 0]
    T = np.eye(4)
    for i in range(6):
        T = T @ _standard(a[i], alpha[i], d[i], q[i])
    return T


def panda_fk(q):
    """Franka's Panda DH table, modified convention, plus the 0.107 m flange."""
    a = [0, 0, 0, 0.0825, -0.0825, 0, 0.088]
    d = [0.333, 0, 0.316, 0, 0.384, 0, 0]
    alpha = [0, -math.pi / 2, math.pi / 2, math.pi / 2, -math.pi / 2, math.pi / 2, math.pi / 2]
    T = np.eye(4)
    for i in range(7):
        T = T @ _modified(a[i], alpha[i], d[i], q[i])
    return T @ _modified(0, 0, 0.107, 0)


def _random_qs(robot, k=20, seed=0):
    return np.random.default_rng(seed).uniform(robot.lower, robot.upper, size=(k, robot.n))


def test_baxter_home_is_the_seeds_gst0():
    T = robots.baxter().fk(np.zeros(7))
    np.testing.assert_allclose(T[:3, 3], [0.73339, 0.73339, 0.19135], atol=5e-6)
    Rz = np.array([[C, C, 0], [-C, C, 0], [0, 0, 1]])  # Rz(-π/4)
    np.testing.assert_allclose(T[:3, :3], Rz, atol=1e-15)
    np.testing.assert_allclose(T, BAXTER_HOME, atol=1e-15)


def test_baxter_equals_product_of_exponentials_of_the_design_table():
    robot = robots.baxter()
    for q in _random_qs(robot):
        expected = poe(BAXTER_AXES, BAXTER_POINTS, ("revolute",) * 7, BAXTER_HOME, q)
        np.testing.assert_allclose(robot.fk(q), expected, atol=1e-12)


def test_baxter_names_limits_and_speeds_are_the_design_table():
    robot = robots.baxter()
    assert robot.names == ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
    np.testing.assert_array_equal(
        robot.lower, [-1.70168, -2.147, -3.05418, -0.05, -3.059, -1.5708, -3.059]
    )
    np.testing.assert_array_equal(
        robot.upper, [1.70168, 1.047, 3.05418, 2.618, 3.059, 2.094, 3.059]
    )
    np.testing.assert_array_equal(robot.velocity_limits, [1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0])
    assert robots.BAXTER.reach == pytest.approx(L)
    assert robots.BAXTER.wrist_height == pytest.approx(L1 - L4 - L6)


def test_ur5e_equals_its_dh_chain():
    robot = robots.ur5e()
    assert robot.n == 6
    np.testing.assert_array_equal(robot.upper, [2 * math.pi] * 6)
    np.testing.assert_array_equal(robot.lower, [-2 * math.pi] * 6)
    np.testing.assert_allclose(robot.fk(np.zeros(6))[:3, 3], [-0.8172, -0.2329, 0.0628], atol=1e-12)
    for q in _random_qs(robot):
        np.testing.assert_allclose(robot.fk(q), ur5e_fk(q), atol=1e-12)


def test_panda_equals_its_dh_chain_and_its_home_is_outside_its_limits():
    robot = robots.panda()
    np.testing.assert_allclose(robot.fk(np.zeros(7))[:3, 3], [0.088, 0.0, 0.926], atol=1e-12)
    violation = robot.limit_violation(robot.q_home)
    assert violation[3] == pytest.approx(0.0698)
    assert np.count_nonzero(violation) == 1
    np.testing.assert_array_equal(robot.lower[3], -3.0718)
    for q in _random_qs(robot):
        np.testing.assert_allclose(robot.fk(q), panda_fk(q), atol=1e-12)


@pytest.mark.parametrize("name", ["ur5e", "panda"])
def test_dh_arms_equal_product_of_exponentials_of_their_screw_chain(name):
    from sclerp_qp.robot.dh import dh_to_screws

    robot = robots.get(name)
    if name == "ur5e":
        chain = dh_to_screws(robots.UR5E_DH, "standard")
    else:
        chain = dh_to_screws(robots.PANDA_DH, "modified", tool=_modified(0, 0, 0.107, 0))
    for q in _random_qs(robot, k=10):
        expected = poe(chain.axes, chain.points, chain.joint_types, chain.home, q)
        np.testing.assert_allclose(robot.fk(q), expected, atol=1e-12)


def test_scara_equals_product_of_exponentials_and_its_quill_moves_straight_down():
    robot = robots.scara()
    assert robot.joint_types == SCARA_TYPES
    for q in _random_qs(robot):
        expected = poe(SCARA_AXES, SCARA_POINTS, SCARA_TYPES, SCARA_HOME, q)
        np.testing.assert_allclose(robot.fk(q), expected, atol=1e-12)
        lifted = q.copy()
        lifted[2] = 0.0
        drop = robot.fk(q)[:3, 3] - robot.fk(lifted)[:3, 3]
        np.testing.assert_allclose(drop, [0.0, 0.0, -q[2]], atol=1e-12)


def test_bundled_names_and_lookup():
    assert sorted(robots.BUNDLED) == ["baxter", "panda", "scara", "ur5e"]
    for name in robots.BUNDLED:
        robot = robots.get(name)
        assert robot.ee_site == "ee"
        assert np.all(robot.lower <= robot.upper) and np.all(robot.velocity_limits > 0)
    assert robots.get("baxter") is not robots.get("baxter")
    with pytest.raises(
        UnknownChoiceError, match="'kuka'; valid choices: baxter, panda, scara, ur5e"
    ):
        robots.get("kuka")
