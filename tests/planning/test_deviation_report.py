"""Tests of planning.deviation_report: forced deviation as a bound on poses, detours named."""

from __future__ import annotations

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.geometry.screw import ScrewMotion
from sclerp_qp.ik.collision import ObstacleAvoidance
from sclerp_qp.planning.deviation_report import (
    DETOUR_FLOOR,
    DETOUR_RATIO,
    deviation_report,
    obstacle_forced,
)
from sclerp_qp.planning.diagnostics import BranchExit, ForcedDeviation

FORCED = ForcedDeviation((0.40, 0.60), 0.0015 + 0.1 * 0.093, 0.0015, 0.093)


def test_a_path_within_the_forced_deviation_is_said_to_be_forced():
    report = deviation_report(0.0015, 0.093, FORCED, None)
    text = "; ".join(report.sentences)
    assert "1.50 mm and 0.093 rad away, which the limits force there (a bound on poses" in text
    assert "more than that" not in text and "detour" not in text
    assert report.detour_ratio == pytest.approx(max(0.0015 / DETOUR_FLOOR[0], 0.093 / 0.093))


def test_a_path_beyond_the_forced_deviation_gives_both_numbers_and_what_is_forced():
    """Issue 22's case: 1.5 mm and 0.093 rad per pose, while the path turns the hand 3.14 rad."""
    report = deviation_report(0.012, 3.14, FORCED, None)
    text = "; ".join(report.sentences)
    assert "this path leaves the screw by 12.00 mm and 3.140 rad, more than that" in text
    assert "the limits are shown to force the 1.50 mm and 0.093 rad, not the rest" in text
    assert report.detour_ratio == pytest.approx(3.14 / 0.093)
    assert f"a detour ({3.14 / 0.093:.1f} times the forced deviation)" in text


def test_nothing_forced_and_far_off_the_screw_is_a_detour_not_forced():
    report = deviation_report(0.18, 3.1, None, None)
    assert report.detour_ratio == pytest.approx(max(0.18 / 0.005, 3.1 / 0.05))
    (sentence,) = report.sentences
    assert "every sampled pose of the screw was reached inside the limits" in sentence
    assert "none of this detour is shown to be forced" in sentence


@pytest.mark.parametrize(("position", "orientation"), [(0.0099, 0.01), (0.002, 0.099)])
def test_a_path_within_10_mm_and_0_1_rad_is_never_a_detour(position, orientation):
    report = deviation_report(position, orientation, None, None)
    assert report.detour_ratio <= DETOUR_RATIO and report.sentences == ()


def test_a_branch_exit_forces_an_amount_not_shown_so_no_ratio():
    exit_ = BranchExit(0.31, 1, "elbow", "lower")
    report = deviation_report(0.4, 0.0, None, exit_)
    assert report.detour_ratio is None
    assert report.sentences == (exit_.sentence(),)


def test_a_ball_on_the_screw_forces_the_hand_off_by_its_radius_and_clearance():
    robot = sq.robots.baxter()
    q0 = np.array([0.3, -0.5, 0.2, 1.2, 0.1, 0.4, 0.0])
    T0, T1 = robot.fk(q0), robot.fk(q0 + 0.3)
    motion = ScrewMotion.between(T0, T1)
    ball = sq.Sphere(motion.at(0.5)[:3, 3], 0.04, name="ball")
    avoid = ObstacleAvoidance(robot, [ball], 0.01)
    near = obstacle_forced(avoid, motion)
    assert near is not None and near.obstacle == "ball"
    a, b = near.tau_range
    assert a < 0.5 < b
    # the site sits inside its capsule: the capsule's depth adds to the radius and clearance
    assert near.position == pytest.approx(0.04 + 0.01 - avoid.hand_offset(), abs=1e-9)
    assert avoid.hand_offset() < 0.0
    far = ObstacleAvoidance(robot, [sq.Sphere((2.0, 2.0, 2.0), 0.04)], 0.01)
    assert obstacle_forced(far, motion) is None


def test_a_blend_detour_is_named_in_the_result():
    from sclerp_qp.apps.bench.plan import make_cases

    robot = sq.robots.panda()
    case = make_cases(robot, "panda", "global", 1)[0]
    res = sq.plan(robot, case.q_start, case.T_goal, repairs=("blend",))
    assert res.success and res.repair is sq.Repair.BLEND
    ratio = max(
        res.max_deviation_position / DETOUR_FLOOR[0],
        res.max_deviation_orientation / DETOUR_FLOOR[1],
    )
    assert res.screw_leaves_reach is None and res.detour_ratio == pytest.approx(ratio)
    assert res.detour_ratio > DETOUR_RATIO and "a detour (" in res.message
