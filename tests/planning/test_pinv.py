"""Tests for sclerp_qp.planning.pinv: the seed's B matrix and step against finite differences."""

import numpy as np

from sclerp_qp import robots
from sclerp_qp.geometry.dualquat import quat_from_matrix, quat_to_matrix
from sclerp_qp.planning.pinv import gamma_jacobian, pinv_step


def test_gamma_jacobian_maps_gamma_rate_to_spatial_twist():
    robot = robots.baxter()
    q = np.array([0.1, -0.4, 0.3, 1.2, -0.2, 0.5, 0.1])
    qdot = np.array([0.3, -0.1, 0.2, 0.4, -0.5, 0.1, 0.2])
    h = 1e-6

    def gamma(T):
        Q = quat_from_matrix(T[:3, :3])
        return np.concatenate([T[:3, 3], Q if Q[0] >= 0 else -Q])

    T, J_s = robot.kinematics(q)
    g_dot = (gamma(robot.fk(q + h * qdot)) - gamma(robot.fk(q - h * qdot))) / (2 * h)
    np.testing.assert_allclose(gamma_jacobian(gamma(T)) @ g_dot, J_s @ qdot, atol=1e-6)
    np.testing.assert_allclose(quat_to_matrix(gamma(T)[3:]), T[:3, :3], atol=1e-12)


def test_pinv_step_follows_a_small_twist():
    robot = robots.baxter()
    q = np.array([0.1, -0.4, 0.3, 1.2, -0.2, 0.5, 0.1])
    T, J_s = robot.kinematics(q)
    dq_true = 1e-6 * np.array([1.0, -2.0, 0.5, 1.5, -1.0, 2.0, 0.3])

    def gamma(T):
        return np.concatenate([T[:3, 3], quat_from_matrix(T[:3, :3])])

    g0, g1 = gamma(T), gamma(robot.fk(q + dq_true))
    if g0[3:] @ g1[3:] < 0:
        g1[3:] *= -1
    dq = pinv_step(J_s, g0, g1)
    np.testing.assert_allclose(J_s @ dq, J_s @ dq_true, atol=1e-11)
