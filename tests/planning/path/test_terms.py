"""Tests for sclerp_qp.planning.path.terms: the waypoints' errors and their linearisation."""

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.apps.bench.cases import make_cases
from sclerp_qp.geometry.se3 import pose_error
from sclerp_qp.planning import path as po
from sclerp_qp.planning.joint_line import joint_line
from sclerp_qp.planning.path.optimize import resample
from sclerp_qp.planning.path.tau import monotone_tau
from sclerp_qp.planning.path.terms import waypoint_terms


def test_the_linearisation_matches_finite_differences():
    robot = sq.robots.get("ur5e")
    case = make_cases(robot, "ur5e", "global", 2)[1]
    problem = po.path_problem(robot, case.q_start, case.T_goal)
    Q = resample(np.array(joint_line(case.q_start, case.q_goal, problem.step)), 12)
    tau = monotone_tau(problem, Q)
    terms = waypoint_terms(problem, Q, tau)
    for k in range(12):  # each row's error against its own tau, recomputed by FK
        e = pose_error(robot.fk(Q[k]), problem.motion.at(tau[k]))
        assert np.allclose(terms.e[k], e, atol=1e-12)
        assert terms.c[k] == pytest.approx(np.linalg.norm(e[:3]) + 0.1 * np.linalg.norm(e[3:]))
    delta = np.random.default_rng(1).normal(size=(12, robot.n + 1)) * 1e-6
    delta[-1, -1] = 0.0
    moved = waypoint_terms(problem, Q + delta[:, :-1], tau + delta[:, -1])
    predicted = terms.e + np.einsum("kij,kj->ki", terms.M, delta)
    change = np.abs(moved.e - terms.e).max()
    assert change > 1e-7
    assert np.abs(moved.e - predicted).max() < 1e-3 * change
    # The combined error's gradient, away from the last row (at the goal the norm has a kink).
    c_lin = terms.c + np.sum(terms.g * delta, axis=1)
    assert np.abs(moved.c - c_lin)[:-1].max() < 1e-3 * change
