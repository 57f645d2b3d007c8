"""Tests for sclerp_qp.geometry.se3: the point Jacobian by finite differences, the pose error."""

import numpy as np
import pytest

from sclerp_qp import robots
from sclerp_qp.geometry.se3 import point_jacobian, pose_error
from sclerp_qp.geometry.so3 import rotation_vector


@pytest.mark.parametrize("name", ["baxter", "panda", "scara", "ur5e"])
def test_point_jacobian_matches_finite_differences(name):
    robot = robots.get(name)
    rng = np.random.default_rng(3)
    q = rng.uniform(robot.lower, robot.upper)
    T, J_s = robot.kinematics(q)
    J = point_jacobian(T, J_s)
    h = 1e-6
    for j in range(robot.n):
        dq = np.zeros(robot.n)
        dq[j] = h
        Tp, Tm = robot.fk(q + dq), robot.fk(q - dq)
        v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        w = rotation_vector(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * h)
        np.testing.assert_allclose(J[:3, j], v, atol=1e-6)
        np.testing.assert_allclose(J[3:, j], w, atol=1e-6)


def test_pose_error_is_zero_at_target_and_first_order_elsewhere():
    robot = robots.baxter()
    q = np.full(7, 0.2)
    T, J_s = robot.kinematics(q)
    np.testing.assert_allclose(pose_error(T, T), 0.0, atol=1e-15)
    dq = 1e-5 * np.arange(1, 8)
    e = pose_error(T, robot.fk(q + dq))
    np.testing.assert_allclose(e, point_jacobian(T, J_s) @ dq, atol=2e-8)  # |dq|^2 terms
