"""Tests for sclerp_qp.planning.path.qp_backends: every backend gives a valid path, PIQP falls
back to OSQP."""

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.apps.bench.cases import make_cases
from sclerp_qp.planning import path as po
from sclerp_qp.planning.joint_line import joint_line
from sclerp_qp.planning.path import qp_backends as qb


def _small_problem():
    robot = sq.robots.get("ur5e")
    case = make_cases(robot, "ur5e", "global", 2)[1]
    problem = po.path_problem(robot, case.q_start, case.T_goal)
    initial = [np.array(joint_line(case.q_start, case.q_goal, problem.step))]
    return robot, case, problem, initial


_SMALL = {"waypoints": 30, "prescreen": 1, "keep": 1, "screen_iterations": 2, "iterations": 4}


@pytest.mark.parametrize("solver", po.SOLVERS)
def test_every_backend_gives_a_valid_path(solver, path_checker):
    robot, case, problem, initial = _small_problem()
    opts = po.OptimizerOptions(solver=solver, **_SMALL)
    out = po.optimize_path(problem, case.q_start, initial, opts)
    assert out is not None and out.qp_solves > 0
    path_checker(robot, problem, case.q_start, out)


def test_the_default_backend_is_piqp_when_installed_and_osqp_takes_over_when_it_fails(
    monkeypatch, path_checker
):
    pytest.importorskip("piqp")
    assert qb.piqp_available()
    backend = qb.backend_for("auto")
    assert isinstance(backend, qb.FallbackBackend) and backend.name == "piqp"
    assert isinstance(qb.backend_for("osqp"), qb.OsqpBackend)

    def broken(self, *args):
        raise RuntimeError("piqp broke")

    monkeypatch.setattr(qb.PiqpBackend, "solve", broken)
    robot, case, problem, initial = _small_problem()
    out = po.optimize_path(problem, case.q_start, initial, po.OptimizerOptions(**_SMALL))
    assert out is not None
    path_checker(robot, problem, case.q_start, out)
    monkeypatch.setattr(qb, "piqp_available", lambda: False)  # PIQP missing: OSQP
    assert isinstance(qb.backend_for("piqp"), qb.OsqpBackend)


def test_a_qp_piqp_finds_infeasible_goes_to_osqp_alone(monkeypatch):
    pytest.importorskip("piqp")
    import scipy.sparse as sparse

    P = sparse.csc_matrix(np.eye(2))
    A = sparse.csc_matrix(np.vstack([np.eye(2), [[1.0, 1.0]]]))
    q, lo, hi = np.array([-1.0, -1.0]), np.array([-1.0, -1.0, -np.inf]), np.array([1, 1, 0.5])
    backend = qb.backend_for("piqp")
    x, y = backend.solve(P, q, A, lo, hi, 2, True, True)
    assert np.allclose(x, [0.25, 0.25], atol=1e-5) and y[2] == pytest.approx(0.75, abs=1e-4)

    def infeasible(self, *args):
        raise qb.InfeasibleQP("infeasible")

    monkeypatch.setattr(qb.PiqpBackend, "solve", infeasible)
    x, y = backend.solve(P, q, A, lo, hi, 2, False, True)  # OSQP, for this QP alone
    assert np.allclose(x, [0.25, 0.25], atol=1e-3) and y[2] == pytest.approx(0.75, abs=1e-2)
    assert backend.name == "piqp" and not backend.failed
