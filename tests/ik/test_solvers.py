"""Tests for sclerp_qp.ik.solvers: the row QP's solve against its closed form, rows checked."""

import subprocess
import sys

import numpy as np
import pytest

from sclerp_qp.errors import InvalidInputError
from sclerp_qp.ik.solvers import check_rows, solve_box_qp
from sclerp_qp.ik.weights import QpWeights


def _qp(J, e, w):
    """``0.5 |W (J dq - e)|^2 + 0.5 damping |dq|^2`` as ``(H, c)``."""
    WJ = w.task[:, None] * J
    return WJ.T @ WJ + w.damping * np.eye(J.shape[1]), -(WJ.T @ (w.task * e))


@pytest.mark.parametrize("solver", ["daqp", "osqp"])
def test_the_solve_equals_damped_least_squares_when_the_box_is_slack(solver):
    rng = np.random.default_rng(0)
    J = rng.normal(size=(6, 7))
    e = 1e-3 * rng.normal(size=6)
    w = QpWeights(damping=1e-4)
    W2 = np.diag(w.task**2)
    expected = np.linalg.solve(J.T @ W2 @ J + w.damping * np.eye(7), J.T @ W2 @ e)
    got = solve_box_qp(*_qp(J, e, w), -np.ones(7), np.ones(7), solver=solver)
    np.testing.assert_allclose(got, expected, atol=1e-6 if solver == "osqp" else 1e-10)


@pytest.mark.parametrize("solver", ["daqp", "osqp"])
def test_the_solve_never_leaves_the_box(solver):
    rng = np.random.default_rng(1)
    for _ in range(20):
        J = rng.normal(size=(6, 7))
        e = rng.normal(size=6)
        lb, ub = -rng.uniform(0, 0.05, 7), rng.uniform(0, 0.05, 7)
        dq = solve_box_qp(*_qp(J, e, QpWeights()), lb, ub, solver=solver)
        assert np.all(dq >= lb) and np.all(dq <= ub)


def test_the_solve_respects_extra_rows():
    J = np.eye(6, 7)
    e = np.array([1.0, 0, 0, 0, 0, 0])
    G = np.zeros((1, 7))
    G[0, 0] = 1.0
    dq = solve_box_qp(*_qp(J, e, QpWeights()), -np.ones(7), np.ones(7), G, np.array([0.25]))
    assert dq[0] <= 0.25 + 1e-9
    assert dq[0] > 0.2


def test_osqp_prints_nothing(capfd):
    rng = np.random.default_rng(2)
    J = rng.normal(size=(6, 7))
    e = 1e-3 * rng.normal(size=6)  # no bound active: where OSQP's polish would print
    solve_box_qp(*_qp(J, e, QpWeights()), -np.ones(7), np.ones(7), solver="osqp")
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
from sclerp_qp.ik.solvers import solve_box_qp
try:
    solve_box_qp(np.eye(7), np.ones(7), -np.ones(7), np.ones(7),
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
