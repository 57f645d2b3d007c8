"""Tests for sclerp_qp.steps: Jacobians by finite differences, the QP against its closed form."""

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sclerp_qp import robots
from sclerp_qp.errors import InvalidInputError
from sclerp_qp.geometry.dualquat import quat_from_matrix, quat_to_matrix
from sclerp_qp.geometry.se3 import point_jacobian, pose_error
from sclerp_qp.geometry.so3 import hat, rotation_vector
from sclerp_qp.ik.qp import QpWeights, check_rows, qp_step
from sclerp_qp.planning.pinv import gamma_jacobian, pinv_step


def _rodrigues(w):
    theta = np.linalg.norm(w)
    if theta == 0.0:
        return np.eye(3)
    K = hat(w / theta)
    return np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * K @ K


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-1, 1), min_size=3, max_size=3),
    st.floats(0.0, np.pi),
)
def test_rotation_vector_inverts_rodrigues(axis, angle):
    u = np.array(axis)
    if np.linalg.norm(u) < 1e-3:
        return
    w = angle * u / np.linalg.norm(u)
    got = rotation_vector(_rodrigues(w))
    np.testing.assert_allclose(_rodrigues(got), _rodrigues(w), atol=1e-9)
    assert abs(np.linalg.norm(got) - angle) < 1e-7


@pytest.mark.parametrize("angle", [np.pi, np.pi - 1e-7, np.pi - 1e-5])
def test_rotation_vector_near_pi(angle):
    u = np.array([0.3, -0.5, 0.81])
    u /= np.linalg.norm(u)
    got = rotation_vector(_rodrigues(angle * u))
    np.testing.assert_allclose(_rodrigues(got), _rodrigues(angle * u), atol=1e-9)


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


@pytest.mark.parametrize("solver", ["daqp", "osqp"])
def test_qp_step_equals_damped_least_squares_when_the_box_is_slack(solver):
    rng = np.random.default_rng(0)
    J = rng.normal(size=(6, 7))
    e = 1e-3 * rng.normal(size=6)
    w = QpWeights(damping=1e-4)
    W2 = np.diag(w.task**2)
    expected = np.linalg.solve(J.T @ W2 @ J + w.damping * np.eye(7), J.T @ W2 @ e)
    got = qp_step(J, e, -np.ones(7), np.ones(7), w, solver=solver)
    np.testing.assert_allclose(got, expected, atol=1e-6 if solver == "osqp" else 1e-10)


@pytest.mark.parametrize("solver", ["daqp", "osqp"])
def test_qp_step_never_leaves_the_box(solver):
    rng = np.random.default_rng(1)
    for _ in range(20):
        J = rng.normal(size=(6, 7))
        e = rng.normal(size=6)
        lb, ub = -rng.uniform(0, 0.05, 7), rng.uniform(0, 0.05, 7)
        dq = qp_step(J, e, lb, ub, QpWeights(), solver=solver)
        assert np.all(dq >= lb) and np.all(dq <= ub)


def test_qp_step_respects_extra_rows():
    J = np.eye(6, 7)
    e = np.array([1.0, 0, 0, 0, 0, 0])
    G = np.zeros((1, 7))
    G[0, 0] = 1.0
    dq = qp_step(J, e, -np.ones(7), np.ones(7), QpWeights(), G=G, h=np.array([0.25]))
    assert dq[0] <= 0.25 + 1e-9
    assert dq[0] > 0.2


def test_osqp_prints_nothing(capfd):
    rng = np.random.default_rng(2)
    J = rng.normal(size=(6, 7))
    e = 1e-3 * rng.normal(size=6)  # no bound active: where OSQP's polish would print
    qp_step(J, e, -np.ones(7), np.ones(7), QpWeights(), solver="osqp")
    assert capfd.readouterr().out == ""


@pytest.mark.parametrize(
    ("G_shape", "h_shape"),
    [
        pytest.param(*shapes, marks=pytest.mark.slow)  # a Python start-up each
        for shapes in (((1, 3), (1,)), ((2, 7), (5,)), ((7,), (1,)), ((1, 7), (1, 1)))
    ],
)
def test_rows_of_the_wrong_shape_are_refused_before_the_solver(G_shape, h_shape):
    # daqp reads G and h by the sizes it is told: unchecked, these crash the process.
    code = f"""
import numpy as np
from sclerp_qp.errors import InvalidInputError
from sclerp_qp.ik.qp import QpWeights, qp_step
try:
    qp_step(np.eye(6, 7), np.ones(6), -np.ones(7), np.ones(7), QpWeights(),
            G=np.ones({G_shape}), h=np.ones({h_shape}))
except InvalidInputError as exc:
    print(exc)
"""
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert out.returncode == 0, out.stderr
    assert f"got G {G_shape} and h {h_shape}" in out.stdout
    assert "(m, 7)" in out.stdout


def test_check_rows_names_the_source():
    with pytest.raises(InvalidInputError, match=r"^my limit: .*got G \(1, 3\) and h \(1,\)"):
        check_rows(np.ones((1, 3)), np.ones(1), 7, "my limit")
    G, h = check_rows([[1.0, 2.0]], [np.inf], 2, "ok")
    assert G.shape == (1, 2) and h.shape == (1,)
