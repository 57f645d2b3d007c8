"""Tests for sclerp_qp.ik.pose_loop: the one loop that drives q to a pose, judged by FK."""

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.geometry.se3 import pose_error
from sclerp_qp.ik.pose_loop import FINAL_MARGIN, RowBox, Stall, Tolerance, converge, drive
from sclerp_qp.ik.row_qp import RowQP

TOL = Tolerance(1e-4, 1e-3)


@pytest.fixture(scope="module")
def panda():
    return sq.robots.panda()


def _errors(robot, q, T):
    e = pose_error(robot.fk(q), T)
    return float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))


def test_a_near_target_is_reached_inside_the_box_and_every_solve_counted(panda, counting_row):
    q0 = np.array([0.1, 0.2, -0.1, -1.5, 0.1, 1.4, 0.3])
    T = panda.fk(q0 + 0.03)
    row = counting_row(RowQP(panda))
    box = RowBox.around(q0, panda.lower, panda.upper, np.full(panda.n, 0.1))
    got = drive(row, panda.kinematics, q0, T, TOL.final, box, 4)
    p, w = _errors(panda, got.q, T)
    assert got.reached and p <= TOL.final.position and w <= TOL.final.orientation
    assert np.all(got.q >= box.lo) and np.all(got.q <= box.hi)
    assert got.solves == row.solves >= 1
    assert got.error == pytest.approx(p + 0.1 * w) and got.error_before > got.error


def test_a_box_that_binds_stops_early_with_the_best_iterate_when_asked(panda, counting_row):
    q0 = np.array([0.1, 0.2, -0.1, -1.5, 0.1, 1.4, 0.3])
    T = panda.fk(q0 + 0.5)  # far beyond one row's box
    box = RowBox.around(q0, panda.lower, panda.upper, np.full(panda.n, 0.01))
    row = counting_row(RowQP(panda))
    got = drive(row, panda.kinematics, q0, T, TOL, box, 50, keep_best=True)
    assert not got.reached and got.solves < 50  # the error stopped halving
    assert np.all(got.q >= box.lo) and np.all(got.q <= box.hi)
    p, w = _errors(panda, got.q, T)
    assert got.error == pytest.approx(p + 0.1 * w) and got.error < got.error_before


def test_far_targets_and_a_moving_box_reach_a_distant_goal_like_the_goal_ik(panda):
    q0 = np.array([0.0, -0.3, 0.0, -1.5, 0.0, 1.2, 0.0])
    q_goal = np.array([0.8, 0.3, 0.5, -2.2, 0.6, 1.9, -0.5])
    T = panda.fk(q_goal)
    got = drive(
        RowQP(panda),
        panda.kinematics,
        np.clip(q0, panda.lower, panda.upper),
        T,
        TOL.final,
        lambda q: RowBox.around(q, panda.lower, panda.upper, 0.5),
        200,
        stall=Stall(0.99, 10),
        far=True,
    )
    p, w = _errors(panda, got.q, T)
    assert got.reached and p <= TOL.final.position and w <= TOL.final.orientation
    assert np.all(got.q >= panda.lower) and np.all(got.q <= panda.upper)


def test_converge_appends_rows_within_the_step_that_end_at_the_goal(panda):
    q0 = np.array([0.1, 0.2, -0.1, -1.5, 0.1, 1.4, 0.3])
    T = panda.fk(q0 + 0.2)
    step = np.full(panda.n, 0.05)

    def box_of(q):
        return RowBox.around(q, panda.lower, panda.upper, step)

    rows, solves, reached = converge(RowQP(panda), panda.kinematics, q0, T, TOL.final, box_of, 40)
    assert reached and solves >= len(rows) > 1
    path = np.vstack([q0, *rows])
    assert np.all(np.abs(np.diff(path, axis=0)) <= step + 1e-12)
    p, w = _errors(panda, rows[-1], T)
    assert p <= TOL.final.position and w <= TOL.final.orientation


def test_the_final_tolerance_is_the_margin_of_the_tolerance():
    assert TOL.final == Tolerance(FINAL_MARGIN * 1e-4, FINAL_MARGIN * 1e-3)
    assert TOL.met(1e-4, 1e-3) and not TOL.met(1.1e-4, 0.0) and not TOL.met(0.0, 1.1e-3)
