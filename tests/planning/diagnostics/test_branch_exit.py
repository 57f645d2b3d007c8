"""Tests of planning.diagnostics.branch_exit: the screw's only branch from q_start and where it
leaves the limits, checked against the seed's pinv steps (which follow the screw and ignore the
limits)."""

from __future__ import annotations

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.apps.bench.cases import make_cases
from sclerp_qp.geometry.screw import ScrewMotion
from sclerp_qp.ik.pose_loop import Tolerance
from sclerp_qp.planning.diagnostics import screw_branch_exit
from sclerp_qp.planning.evaluate import combined_deviations


@pytest.fixture(scope="module")
def ur5e() -> sq.Robot:
    return sq.robots.ur5e()


def _exit(robot: sq.Robot, q_start: np.ndarray, T_goal: np.ndarray):
    motion = ScrewMotion.between(robot.fk(q_start), T_goal)
    return screw_branch_exit(
        robot, motion, q_start, robot.lower, robot.upper, Tolerance(1e-4, 1e-3)
    )


@pytest.mark.parametrize("index", [4, 11])
def test_the_exit_is_where_the_pinv_steps_along_the_screw_take_the_joint_past_its_limit(
    ur5e, index
):
    case = make_cases(ur5e, "ur5e", "global", index + 1)[index]
    found = _exit(ur5e, case.q_start, case.T_goal)
    assert found is not None
    assert ur5e.names[found.joint] == found.name
    # pinv follows the screw from q_start and only checks the limits: the same (unique) branch.
    res = sq.plan(ur5e, case.q_start, case.T_goal, method="pinv", max_step=0.02)
    limit = ur5e.lower if found.side == "lower" else ur5e.upper
    sign = -1.0 if found.side == "lower" else 1.0
    past = sign * (res.q[:, found.joint] - limit[found.joint]) > 0.0
    assert past.any()
    first = int(np.argmax(past))
    T_start = ur5e.fk(case.q_start)
    on_screw = combined_deviations(res.poses[: first + 1], T_start, case.T_goal)
    assert on_screw.max() < 5e-2  # pinv (open loop) was still near the screw when it crossed
    # the crossing row's nearest screw parameter is the reported tau
    taus = np.linspace(0.0, 1.0, 2001)
    path = ScrewMotion.between(T_start, case.T_goal).at(taus)
    nearest = taus[np.argmin(np.linalg.norm(path[:, :3, 3] - res.poses[first, :3, 3], axis=1))]
    assert abs(nearest - found.tau) < 0.03  # pinv rows are about 0.015 apart in tau
    # no other joint left its limits earlier
    inside = (res.q[:first] >= ur5e.lower - 1e-12) & (res.q[:first] <= ur5e.upper + 1e-12)
    assert inside.all()


def test_planning_such_a_case_reports_the_exit_and_leaves_the_screw(ur5e):
    case = make_cases(ur5e, "ur5e", "global", 12)[11]
    res = sq.plan(ur5e, case.q_start, case.T_goal)
    assert res.success
    exit_ = res.screw_branch_exit
    assert exit_ is not None and exit_ == _exit(ur5e, case.q_start, case.T_goal)
    assert "no path inside the limits follows the screw past tau" in res.message
    assert exit_.name in res.message
    assert res.max_deviation_position > 0.01  # by FK in the result: the path had to leave it


def test_an_exit_is_claimed_only_where_the_planner_had_to_leave_the_screw(ur5e):
    claims = 0
    for case in make_cases(ur5e, "ur5e", "local", 8):
        res = sq.plan(ur5e, case.q_start, case.T_goal)
        found = _exit(ur5e, case.q_start, case.T_goal)
        assert res.success
        if found is not None:
            claims += 1
            assert res.max_deviation_position > 1e-3 and res.screw_branch_exit == found
        else:
            assert res.screw_branch_exit is None
    assert 0 < claims < 8  # both kinds were checked


def test_a_redundant_arm_gets_no_claim():
    panda = sq.robots.panda()
    case = make_cases(panda, "panda", "global", 1)[0]
    assert _exit(panda, case.q_start, case.T_goal) is None


def test_a_singular_start_gets_no_claim(ur5e):
    q = np.zeros(ur5e.n)  # wrist_2 at 0: joints 4 and 6 aligned
    T_goal = ur5e.fk(q + np.array([0.3, -0.4, 0.5, 0.2, 0.6, -0.3]))
    assert _exit(ur5e, q, T_goal) is None
