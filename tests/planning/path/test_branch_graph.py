"""Tests for sclerp_qp.planning.path.branch_graph: every figure recomputed by forward kinematics."""

import itertools

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.apps.bench.cases import make_cases
from sclerp_qp.geometry.se3 import pose_error
from sclerp_qp.planning import path as po
from sclerp_qp.planning.evaluate import combined_screw_deviation
from sclerp_qp.planning.path import branch_graph as bg
from sclerp_qp.planning.repairs import path as path_repair


@pytest.fixture(scope="module")
def scara() -> sq.Robot:
    return sq.robots.scara()


def _check_rows(robot, problem, q_start, rows):
    """rows[0] is q_start exactly, every row inside the limits and within the step bound, the
    last row reaches T_goal (by MuJoCo's FK)."""
    assert np.array_equal(rows[0], q_start)
    assert np.all(rows >= problem.lower) and np.all(rows <= problem.upper)
    assert np.all(np.abs(np.diff(rows, axis=0)) <= problem.step + 1e-12)
    e = pose_error(robot.fk(rows[-1]), problem.T_goal)
    assert np.linalg.norm(e[:3]) <= problem.position_tolerance
    assert np.linalg.norm(e[3:]) <= problem.orientation_tolerance


@pytest.mark.parametrize(("arm", "index"), [("baxter", 27), ("scara", 28), ("ur5e", 77)])
def test_branch_path_rows_are_a_valid_start(arm, index, baxter, scara):
    robot = {"baxter": baxter, "scara": scara}.get(arm) or getattr(sq.robots, arm)()
    case = make_cases(robot, arm, "global", index + 1)[index]
    problem = po.path_problem(robot, case.q_start, case.T_goal)
    rows = bg.branch_path(problem, case.q_start, [case.q_goal], np.random.default_rng(0))
    assert rows is not None
    _check_rows(robot, problem, case.q_start, rows)
    # the optimiser accepts it as a start as given
    po.optimize_path(problem, case.q_start, [rows], po.OptimizerOptions(prescreen=1, keep=1))


def test_branch_path_is_the_bottleneck_path():
    """Two layers after the start: the short way passes a node 5 mm off the screw, the long way
    stays on it; the bottleneck path takes the long way, and among on-screw ways the short one."""
    q0 = np.zeros((1, 1))
    nodes = [
        (q0, np.zeros(1)),
        (np.array([[0.1], [1.0], [1.1]]), np.array([5e-3, 0.0, 0.0])),
        (np.array([[0.2]]), np.zeros(1)),
    ]
    travel = [np.abs(n1[0].T - n0[0]) for n0, n1 in itertools.pairwise(nodes)]
    edge = [np.zeros_like(d) for d in travel]
    path = bg._best_path(nodes, travel, edge, np.inf, 2e-4)
    assert [float(q[0]) for q in path] == [0.0, 1.0, 0.2]
    # an edge error counts like a node's: spoil 0 -> 1.0, and 0 -> 1.1 is next best
    edge[0][0, 1] = 1e-2
    path = bg._best_path(nodes, travel, edge, np.inf, 2e-4)
    assert [float(q[0]) for q in path] == [0.0, 1.1, 0.2]
    # within the travel budget only the short way is left
    assert [float(q[0]) for q in bg._best_path(nodes, travel, edge, 0.5, 2e-4)] == [0.0, 0.1, 0.2]


def test_branch_start_brings_scara_case_28_nearer_the_screw(scara, monkeypatch):
    """The SCARA's global case 28: without the branch start the path repair left the screw by
    580 mm-eq (its shoulder winds the wrong way round), with it by 329 (measured; both without
    the position pass, which alone takes the first to 427)."""
    case = make_cases(scara, "scara", "global", 29)[28]
    T_start = scara.fk(case.q_start)
    first_pass_only = sq.OptimizerOptions(position_pass=False)

    def deviation():
        res = sq.plan(scara, case.q_start, case.T_goal, path_optimizer=first_pass_only)
        assert res.success and res.repair == sq.Repair.PATH
        poses = np.stack([scara.fk(q) for q in res.q])
        return combined_screw_deviation(poses, T_start, case.T_goal)

    with_branch = deviation()
    monkeypatch.setattr(path_repair, "branch_path", lambda *a, **k: None)
    without = deviation()
    assert with_branch < 0.36
    assert without > 0.5
