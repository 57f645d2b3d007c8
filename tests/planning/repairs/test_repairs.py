"""Tests of the repair interface: options choose and order repairs, honest reachability."""

from __future__ import annotations

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.apps.bench.cases import make_cases
from sclerp_qp.planning.repairs import REPAIRS

# Issue 10: a Baxter goal that is the FK of a configuration inside the limits (three joints on
# their limits), once reported unreachable when 14 IK starts all missed it.
Q_START = np.array([-1.70168, -0.995984, -3.05418, -0.05, 1.899235, -1.166202, -3.059])
Q_GOAL = np.array([0.964147, -2.147, 1.85519, 0.814198, 3.059, 2.094, 3.019641])


def _inside(robot, q):
    return bool(np.all(q >= robot.lower) and np.all(q <= robot.upper))


def test_every_repair_kind_but_none_is_registered_under_its_name():
    assert set(REPAIRS) == {r.value for r in sq.Repair if r is not sq.Repair.NONE}
    for name, repair in REPAIRS.items():
        assert repair.kind.value == name


def test_a_goal_inside_the_limits_is_never_called_unreachable():
    robot = sq.robots.baxter()
    assert _inside(robot, Q_GOAL)
    T_goal = robot.fk(Q_GOAL)
    res = sq.plan(robot, Q_START, T_goal)
    assert res.status is sq.Status.REACHED, res.message
    T = robot.fk(res.q[-1])
    assert np.linalg.norm(T[:3, 3] - T_goal[:3, 3]) <= 1e-4
    assert all(_inside(robot, q) for q in res.q)


def test_unknown_repair_names_list_the_valid_ones():
    robot = sq.robots.baxter()
    with pytest.raises(sq.UnknownChoiceError, match=r"unknown repair 'nope'.*blend.*damped"):
        sq.plan(robot, np.zeros(7), robot.fk(np.full(7, 0.1)), repairs=("nope",))
    with pytest.raises(sq.InvalidInputError, match="repairs must be a tuple of repair names"):
        sq.plan(robot, np.zeros(7), robot.fk(np.full(7, 0.1)), repairs="blend")


def _blocked_case():
    """A Panda global case whose straight screw the limits block."""
    robot = sq.robots.panda()
    case = make_cases(robot, "panda", "global", 1)[0]
    return robot, case


def test_repairs_run_in_the_order_given_and_only_those():
    robot, case = _blocked_case()
    plain = sq.plan(robot, case.q_start, case.T_goal, repairs=())
    assert plain.status is sq.Status.STUCK and "repair disabled" in plain.message
    only_joint = sq.plan(robot, case.q_start, case.T_goal, repairs=("joint_space",))
    assert only_joint.repair is sq.Repair.JOINT_SPACE and only_joint.success
    blend_first = sq.plan(robot, case.q_start, case.T_goal, repairs=("blend", "joint_space"))
    # joint_space is a fallback: it does not run once blend reached the goal
    assert blend_first.repair is sq.Repair.BLEND and blend_first.success


def test_a_forced_deviation_is_reported_with_the_stretch_of_the_screw():
    """A SCARA move whose screw sweeps through poses the limits exclude (issue 10)."""
    robot = sq.robots.scara()
    case = make_cases(robot, "scara", "global", 2)[1]
    res = sq.plan(robot, case.q_start, case.T_goal)
    assert res.success and res.repair is not sq.Repair.NONE
    forced = res.screw_leaves_reach
    assert forced is not None
    a, b = forced.tau_range
    assert 0.0 < a <= b < 1.0 and forced.distance > 1e-3
    assert "which the limits force there (a bound on poses, not on paths)" in res.message
    assert f"{forced.position * 1e3:.2f} mm and {forced.orientation:.3f} rad away" in res.message
    # the path leaves the screw by more than the per-pose figure: both numbers are stated
    path = f"{res.max_deviation_position * 1e3:.2f} mm and {res.max_deviation_orientation:.3f} rad"
    assert f"this path leaves the screw by {path}, more than that" in res.message
    # no row of the path reaches the screw there closer than the forced distance, to first order
    assert res.max_deviation_position + 0.1 * res.max_deviation_orientation >= 0.5 * forced.distance


def test_an_on_screw_path_reports_no_forced_deviation():
    robot = sq.robots.baxter()
    q_start = np.array([0.3, -0.5, 0.2, 1.2, 0.1, 0.4, 0.0])
    res = sq.plan(robot, q_start, robot.fk(q_start + 0.1))
    assert res.repair is sq.Repair.NONE and res.screw_leaves_reach is None


def test_the_path_repair_runs_with_the_users_optimizer_options(monkeypatch):
    import sclerp_qp.planning.repairs.path as path_repair

    robot, case = _blocked_case()
    seen = []
    original = path_repair.optimize_path

    def spy(problem, q_start, initial, options=None, **kwargs):
        seen.append(options)
        return original(problem, q_start, initial, options, **kwargs)

    branch_waypoints = []
    original_branch = path_repair.branch_path

    def branch_spy(*args, **kwargs):
        branch_waypoints.append(kwargs.get("waypoints"))
        return original_branch(*args, **kwargs)

    monkeypatch.setattr(path_repair, "optimize_path", spy)
    monkeypatch.setattr(path_repair, "branch_path", branch_spy)
    light = sq.OptimizerOptions(waypoints=60, prescreen=2, keep=1, iterations=4)
    res = sq.plan(robot, case.q_start, case.T_goal, repairs=("path",), path_optimizer=light)
    assert seen == [light]
    assert branch_waypoints == [60]  # the branch graph's edge budget scales with them
    assert res.repair is sq.Repair.PATH and res.success, res.message
    T = robot.fk(res.q[-1])
    assert np.linalg.norm(T[:3, 3] - case.T_goal[:3, 3]) <= 1e-4
    assert all(_inside(robot, q) for q in res.q)
    assert np.max(np.abs(np.diff(res.q, axis=0))) <= 0.1 + 1e-12


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ({"keep": 1}, "path_optimizer must be a sclerp_qp.OptimizerOptions, got dict"),
        (None, "path_optimizer must be a sclerp_qp.OptimizerOptions, got NoneType"),
    ],
)
def test_path_optimizer_options_of_the_wrong_type_are_refused(value, message):
    robot = sq.robots.baxter()
    with pytest.raises(sq.InvalidInputError, match=message):
        sq.plan(robot, np.zeros(7), robot.fk(np.full(7, 0.1)), path_optimizer=value)


def test_bad_optimizer_option_values_name_the_field():
    with pytest.raises(sq.InvalidInputError, match="keep must be an integer >= 1, got 0"):
        sq.OptimizerOptions(keep=0)
    with pytest.raises(
        sq.InvalidInputError, match=r"iterations must be an integer in \[0, 1000\], got 2\.5"
    ):
        sq.OptimizerOptions(iterations=2.5)
    with pytest.raises(sq.InvalidInputError, match="trust_region must be a positive number"):
        sq.OptimizerOptions(trust_region=float("inf"))


def _combined(robot, res, case):
    from sclerp_qp.planning.evaluate import combined_screw_deviation

    poses = np.stack([robot.fk(q) for q in res.q])
    return combined_screw_deviation(poses, robot.fk(case.q_start), case.T_goal)


def test_a_time_budget_stops_the_path_repair_says_so_and_keeps_the_row_repairs_best():
    robot = sq.robots.ur5e()
    case = make_cases(robot, "ur5e", "global", 2)[1]  # a move the path repair takes
    rows_only = sq.plan(robot, case.q_start, case.T_goal, repairs=("null_space", "damped", "blend"))
    hurried = sq.plan(robot, case.q_start, case.T_goal, time_budget=1e-3)
    assert hurried.success, hurried.message
    T = robot.fk(hurried.q[-1])
    assert np.linalg.norm(T[:3, 3] - case.T_goal[:3, 3]) <= 1e-4
    assert np.all(hurried.q >= robot.lower) and np.all(hurried.q <= robot.upper)
    assert "time budget" in hurried.message
    assert hurried.screw_leaves_reach is None  # the diagnosis was skipped, and said so
    assert _combined(robot, hurried, case) <= _combined(robot, rows_only, case) + 1e-12
    full = sq.plan(robot, case.q_start, case.T_goal)
    assert "time budget" not in full.message and full.repair is sq.Repair.PATH


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), "1"])
def test_a_time_budget_must_be_a_positive_number(value):
    robot = sq.robots.ur5e()
    with pytest.raises(sq.InvalidInputError, match="time_budget"):
        sq.plan(robot, np.zeros(robot.n), robot.fk(np.full(robot.n, 0.1)), time_budget=value)
