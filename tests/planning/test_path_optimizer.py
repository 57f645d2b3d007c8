"""Tests for sclerp_qp.planning.path_optimizer: every figure recomputed by forward kinematics."""

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.apps.bench.plan import make_cases
from sclerp_qp.errors import InvalidInputError
from sclerp_qp.geometry.se3 import pose_error
from sclerp_qp.ik.multistart import goal_configurations
from sclerp_qp.planning import path_optimizer as po
from sclerp_qp.planning.context import PlanContext
from sclerp_qp.planning.evaluate import combined_screw_deviation, screw_deviation
from sclerp_qp.planning.options import PlanOptions
from sclerp_qp.planning.tracker import track

ROW_REPAIRS = ("null_space", "damped", "blend", "joint_space")
"""The row-by-row repairs alone (the planner before the path repair)."""


def _tracker(robot):
    ctx = PlanContext.of(robot, PlanOptions())

    def track_rows(q0, T_from, T_to):
        return track(ctx, q0, T_from, T_to).rows

    return track_rows


def _goal_configurations(robot, T_goal, seeds):
    solutions, _ = goal_configurations(
        robot, T_goal, seeds, 12, np.random.default_rng(0), 1e-4, 1e-3, "daqp"
    )
    return [s.q for s in sorted(solutions, key=lambda s: float(np.abs(s.q - seeds[-1]).max()))]


def _optimise(robot, q_start, T_goal):
    problem = po.path_problem(robot, q_start, T_goal)
    first = track(PlanContext.of(robot, PlanOptions()), q_start, robot.fk(q_start), T_goal)
    goals = _goal_configurations(robot, T_goal, [first.rows[-1], q_start])
    initial = po.initial_paths(problem, q_start, goals, first.rows, _tracker(robot))
    return problem, goals, initial, po.optimize_path(problem, q_start, initial)


def _check_path(robot, problem, q_start, out):
    rows = out.rows
    assert np.array_equal(rows[0], q_start)
    assert np.all(rows >= problem.lower) and np.all(rows <= problem.upper)
    assert np.all(rows >= robot.lower) and np.all(rows <= robot.upper)
    assert np.all(np.abs(np.diff(rows, axis=0)) <= problem.step + 1e-12)
    e = pose_error(robot.fk(rows[-1]), problem.T_goal)
    assert out.reached
    assert np.linalg.norm(e[:3]) <= problem.position_tolerance
    assert np.linalg.norm(e[3:]) <= problem.orientation_tolerance
    poses = np.stack([robot.fk(q) for q in rows])
    T_start = robot.fk(q_start)
    assert out.deviation == pytest.approx(
        combined_screw_deviation(poses, T_start, problem.T_goal), rel=1e-9
    )
    dp, dr = screw_deviation(poses, T_start, problem.T_goal)
    assert out.deviation_position == pytest.approx(dp, rel=1e-9)
    assert out.deviation_orientation == pytest.approx(dr, rel=1e-9)


@pytest.fixture(scope="module")
def panda_global():
    """Panda's first global case: the screw is blocked and today's blend repair leaves it far."""
    robot = sq.robots.get("panda")
    case = make_cases(robot, "panda", "global", 1)[0]
    today = sq.plan(robot, case.q_start, case.T_goal, repairs=ROW_REPAIRS)
    problem, goals, initial, out = _optimise(robot, case.q_start, case.T_goal)
    return robot, case, today, problem, goals, initial, out


def test_a_global_path_keeps_the_limits_and_steps_and_reaches_the_goal(panda_global):
    robot, case, _, problem, _, _, out = panda_global
    assert out is not None
    _check_path(robot, problem, case.q_start, out)


def test_a_global_path_stays_far_closer_to_the_screw_than_the_blend_repair(panda_global):
    _, case, today, _, _, _, out = panda_global
    assert today.repair == "blend" and today.max_deviation_position > 0.05
    today_combined = combined_screw_deviation(today.poses, today.T_start, case.T_goal)
    assert out.deviation_position < 0.5 * today.max_deviation_position
    assert out.deviation < 0.5 * today_combined


def test_initial_paths_run_from_the_start_to_a_goal_configuration_within_the_steps(
    panda_global,
):
    robot, case, _, problem, goals, initial, _ = panda_global
    # A partial path + line; a line, a backward track and a meet per goal configuration; two
    # soft-screw paths for each of the first two.
    assert len(initial) == 1 + 3 * len(goals) + 2 * min(2, len(goals))
    lines = [initial[0], *initial[1 : 1 + len(goals)]]
    assert all(any(np.array_equal(rows[-1], g) for g in goals) for rows in lines)
    for rows in initial:
        assert np.array_equal(rows[0], case.q_start)
        assert np.all(np.abs(np.diff(rows, axis=0)) <= problem.step + 1e-12)
        assert np.all(rows >= robot.lower) and np.all(rows <= robot.upper)
        e = pose_error(robot.fk(rows[-1]), case.T_goal)
        assert np.linalg.norm(e[:3]) < 1e-4 and np.linalg.norm(e[3:]) < 1e-3


def test_a_screw_through_the_unreachable_core_still_gives_a_path_to_the_goal():
    # The SCARA's hand cannot come nearer its base axis than |a1 + a2 e^(i 2.5)| = 0.21 m; a pure
    # translation through the axis must leave the screw by about that much.
    robot = sq.robots.get("scara")
    q_start = np.array([-0.9, 1.8, 0.05, 0.3])
    T_start = robot.fk(q_start)
    T_goal = T_start.copy()
    T_goal[:2, 3] = -T_start[:2, 3]
    problem, _, _, out = _optimise(robot, q_start, T_goal)
    assert out is not None
    _check_path(robot, problem, q_start, out)
    assert 0.15 < out.deviation_position < 0.5


def test_extra_rows_are_honoured_on_every_step():
    robot = sq.robots.get("panda")
    q_start = np.array([-1.2, 0.2, 0.0, -1.8, 0.0, 1.6, 0.5])
    q_goal = np.array([0.6, 0.3, 0.2, -1.5, 0.3, 1.9, 0.8])
    T_goal = robot.fk(q_goal)
    cap = 0.015  # joint 0 may advance at most this much a row (it must travel 1.8 rad)
    G = np.zeros((1, robot.n))
    G[0, 0] = 1.0

    def rows(q):
        return G, np.array([cap])

    problem = po.path_problem(robot, q_start, T_goal, row_constraints=rows)
    initial = po.initial_paths(problem, q_start, [q_goal], None, None)
    assert np.max(np.diff(initial[0][:, 0])) > cap  # the joint line breaks the row
    out = po.optimize_path(problem, q_start, initial)
    assert out is not None
    _check_path(robot, problem, q_start, out)
    assert np.all(np.diff(out.rows[:, 0]) <= cap + 1e-12)


def test_the_linearisation_matches_finite_differences():
    robot = sq.robots.get("ur5e")
    case = make_cases(robot, "ur5e", "global", 2)[1]
    problem = po.path_problem(robot, case.q_start, case.T_goal)
    rows = po._joint_line(case.q_start, case.q_goal, problem.step)
    sqp = po._Sqp(problem, case.q_start, po._resample(rows, 12), po.OptimizerOptions(), 3.0)
    terms = sqp.terms
    for k in range(12):  # each row's error against its own tau, recomputed by FK
        e = pose_error(robot.fk(sqp.Q[k]), problem.motion.at(sqp.tau[k]))
        assert np.allclose(terms.e[k], e, atol=1e-12)
        assert terms.c[k] == pytest.approx(np.linalg.norm(e[:3]) + 0.1 * np.linalg.norm(e[3:]))
    delta = np.random.default_rng(1).normal(size=(12, robot.n + 1)) * 1e-6
    delta[-1, -1] = 0.0
    moved = sqp._terms(sqp.Q + delta[:, :-1], sqp.tau + delta[:, -1])
    predicted = terms.e + np.einsum("kij,kj->ki", terms.M, delta)
    change = np.abs(moved.e - terms.e).max()
    assert change > 1e-7
    assert np.abs(moved.e - predicted).max() < 1e-3 * change
    # The combined error's gradient, away from the last row (at the goal the norm has a kink).
    c_lin = terms.c + np.sum(terms.g * delta, axis=1)
    assert np.abs(moved.c - c_lin)[:-1].max() < 1e-3 * change


def test_bad_input_is_named():
    robot = sq.robots.get("ur5e")
    q = np.zeros(robot.n)
    problem = po.path_problem(robot, q, robot.fk(q + 0.3))
    with pytest.raises(InvalidInputError, match="at least one initial path"):
        po.optimize_path(problem, q, [])
    with pytest.raises(InvalidInputError, match="starting at q_start"):
        po.optimize_path(problem, q, [np.ones((3, robot.n))])
    with pytest.raises(InvalidInputError, match="at least one goal configuration"):
        po.initial_paths(problem, q, [], None, None)
    with pytest.raises(InvalidInputError, match="max_step"):
        po.path_problem(robot, q, robot.fk(q), max_step=0.0)
    with pytest.raises(InvalidInputError, match="keep"):
        po.OptimizerOptions(keep=0)


def _small_problem():
    robot = sq.robots.get("ur5e")
    case = make_cases(robot, "ur5e", "global", 2)[1]
    problem = po.path_problem(robot, case.q_start, case.T_goal)
    initial = [po._joint_line(case.q_start, case.q_goal, problem.step)]
    return robot, case, problem, initial


_SMALL = {"waypoints": 30, "prescreen": 1, "keep": 1, "screen_iterations": 2, "iterations": 4}


@pytest.mark.parametrize("solver", po.SOLVERS)
def test_every_backend_gives_a_valid_path(solver):
    robot, case, problem, initial = _small_problem()
    opts = po.OptimizerOptions(solver=solver, **_SMALL)
    out = po.optimize_path(problem, case.q_start, initial, opts)
    assert out is not None and out.qp_solves > 0
    _check_path(robot, problem, case.q_start, out)


def test_the_default_backend_is_piqp_when_installed_and_osqp_takes_over_when_it_fails(
    monkeypatch,
):
    pytest.importorskip("piqp")
    assert po.piqp_available()
    backend = po._backend("auto")
    assert isinstance(backend, po._FallbackBackend) and backend.name == "piqp"
    assert isinstance(po._backend("osqp"), po._OsqpBackend)

    def broken(self, *args):
        raise RuntimeError("piqp broke")

    monkeypatch.setattr(po._PiqpBackend, "solve", broken)
    robot, case, problem, initial = _small_problem()
    out = po.optimize_path(problem, case.q_start, initial, po.OptimizerOptions(**_SMALL))
    assert out is not None
    _check_path(robot, problem, case.q_start, out)
    monkeypatch.setattr(po, "piqp_available", lambda: False)  # PIQP missing: OSQP
    assert isinstance(po._backend("piqp"), po._OsqpBackend)
    with pytest.raises(InvalidInputError, match="solver"):
        po.OptimizerOptions(solver="gurobi")


def test_a_qp_piqp_finds_infeasible_goes_to_osqp_alone(monkeypatch):
    pytest.importorskip("piqp")
    import scipy.sparse as sparse

    P = sparse.csc_matrix(np.eye(2))
    A = sparse.csc_matrix(np.vstack([np.eye(2), [[1.0, 1.0]]]))
    q, lo, hi = np.array([-1.0, -1.0]), np.array([-1.0, -1.0, -np.inf]), np.array([1, 1, 0.5])
    backend = po._backend("piqp")
    x, y = backend.solve(P, q, A, lo, hi, 2, True, True)
    assert np.allclose(x, [0.25, 0.25], atol=1e-5) and y[2] == pytest.approx(0.75, abs=1e-4)

    def infeasible(self, *args):
        raise po._Unsolved("infeasible")

    monkeypatch.setattr(po._PiqpBackend, "solve", infeasible)
    x, y = backend.solve(P, q, A, lo, hi, 2, False, True)  # OSQP, for this QP alone
    assert np.allclose(x, [0.25, 0.25], atol=1e-3) and y[2] == pytest.approx(0.75, abs=1e-2)
    assert backend.name == "piqp" and not backend.failed


def _figures(robot, case, rows):
    """(position, combined) deviation of ``rows`` by FK; the rows checked inside the limits."""
    assert np.all(rows >= robot.lower) and np.all(rows <= robot.upper)
    assert np.max(np.abs(np.diff(rows, axis=0))) <= 0.1 + 1e-12
    e = pose_error(robot.fk(rows[-1]), case.T_goal)
    assert np.linalg.norm(e[:3]) <= 1e-4 and np.linalg.norm(e[3:]) <= 1e-3
    poses = np.stack([robot.fk(q) for q in rows])
    T_start = robot.fk(case.q_start)
    return (
        screw_deviation(poses, T_start, case.T_goal)[0],
        combined_screw_deviation(poses, T_start, case.T_goal),
    )


def test_the_position_pass_takes_the_slack_out_of_a_forced_orientation_detour(baxter):
    # Baxter's global case 70: the wrist must unwind (~3 rad off the screw's orientation, about
    # 0.3 m-eq either way); with the combined measure alone the rows stray 169 mm in position.
    case = make_cases(baxter, "baxter", "global", 71)[70]
    off = sq.plan(
        baxter, case.q_start, case.T_goal, path_optimizer=sq.OptimizerOptions(position_pass=False)
    )
    on = sq.plan(baxter, case.q_start, case.T_goal)
    assert on.repair is sq.Repair.PATH and off.repair is sq.Repair.PATH
    p_off, c_off = _figures(baxter, case, off.q)
    p_on, c_on = _figures(baxter, case, on.q)
    assert p_off > 0.1 and p_on < 0.2 * p_off
    assert c_on <= min(c_off + (p_off - p_on), (1 + po.POSITION_PASS_SLACK) * c_off) + 1e-12


def test_the_position_pass_keeps_a_path_on_the_screw_in_position():
    robot = sq.robots.panda()
    case = make_cases(robot, "panda", "local", 1)[0]
    rows = np.array(
        track(
            PlanContext.of(robot, PlanOptions()), case.q_start, robot.fk(case.q_start), case.T_goal
        ).rows
    )
    problem = po.path_problem(robot, case.q_start, case.T_goal)
    p, c = _figures(robot, case, rows)
    assert p <= 2 * problem.position_tolerance
    path = po.OptimizedPath(rows, True, c, np.nan, np.nan, 0, 0)
    kept = po.tighten_position(problem, case.q_start, path, [rows])
    assert kept.rows is rows and kept.deviation_position == pytest.approx(p, rel=1e-12)


def test_the_position_pass_never_exceeds_its_ceiling(baxter):
    case = make_cases(baxter, "baxter", "global", 71)[70]
    problem = po.path_problem(baxter, case.q_start, case.T_goal)
    first = sq.plan(
        baxter, case.q_start, case.T_goal, path_optimizer=sq.OptimizerOptions(position_pass=False)
    )
    rows = np.asarray(first.q)
    c1 = _figures(baxter, case, rows)[1]
    path = po.OptimizedPath(rows, True, c1, np.nan, np.nan, 0, 0)
    kept = po.tighten_position(problem, case.q_start, path, [rows], ceiling=c1)
    assert _figures(baxter, case, kept.rows)[1] <= c1 + 1e-12


def test_the_position_pass_option_must_be_a_bool():
    with pytest.raises(InvalidInputError, match="position_pass must be True or False, got 1"):
        sq.OptimizerOptions(position_pass=1)
