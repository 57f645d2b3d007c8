"""The forearm set of bench obstacles: short moves pressed on the limits beside two boxes, whose
near path keeps the clearance; and the planner on them (issue 22's detours)."""

from __future__ import annotations

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.apps.bench.forearm_cases import CLEARANCE, FOREARM, forearm_cases
from sclerp_qp.apps.torm import torm_robot
from sclerp_qp.geometry.screw import ScrewMotion
from sclerp_qp.ik.collision import (
    CLEARANCE_TOLERANCE,
    SAFETY_MARGIN,
    ObstacleAvoidance,
    margin_scale,
)
from sclerp_qp.planning.context import PlanContext
from sclerp_qp.planning.evaluate import screw_deviation
from sclerp_qp.planning.joint_line import joint_line
from sclerp_qp.planning.options import PlanOptions
from sclerp_qp.planning.path import PathProblem
from sclerp_qp.planning.path.finish import verify_rows


def _robot(arm):
    return torm_robot() if arm == "panda_capsules" else sq.robots.get(arm)


@pytest.fixture(scope="module", params=["panda", "panda_capsules"])
def cases(request):
    robot = _robot(request.param)
    return robot, forearm_cases(robot, request.param, 3)


def test_every_case_starts_pressed_at_the_kept_distance_with_a_clear_near_path(cases):
    robot, drawn = cases
    assert len(drawn) == 3
    for case in drawn:
        on_limit = np.isclose(case.q_start, robot.lower) | np.isclose(case.q_start, robot.upper)
        assert on_limit.sum() == case.pressed
        box_a, box_b = (ObstacleAvoidance(robot, [b], CLEARANCE) for b in case.boxes)
        assert min(box_a.distances(case.q_start)).distance == pytest.approx(
            CLEARANCE + SAFETY_MARGIN, abs=1e-6
        )
        assert min(box_b.distances(case.q_start)).distance > CLEARANCE + SAFETY_MARGIN
        line = joint_line(case.q_start, case.q_goal, np.full(robot.n, 0.025))
        both = ObstacleAvoidance(robot, case.boxes, CLEARANCE)
        assert both.path_clearance(line).per_row.min() >= CLEARANCE  # the near path keeps it
        T0 = robot.fk(case.q_start)
        move = np.linalg.norm(case.T_goal[:3, 3] - T0[:3, 3])
        assert 0.002 - 1e-6 <= move <= 0.008 + 1e-6
        poses = np.stack([robot.fk(q) for q in line])
        assert screw_deviation(poses, T0, case.T_goal)[0] < 1e-4  # within a hair of the screw


def test_the_near_path_passes_the_step_scaled_rows_and_not_the_full_margin(cases):
    """Why the path repair found no near path among obstacles: every clearance row kept the
    full 2 mm margin, which a pair already at clearance + margin may not enter."""
    robot, drawn = cases
    case = next(c for c in drawn if c.line_clearance < CLEARANCE + SAFETY_MARGIN - 1e-4)
    opts = PlanOptions(obstacles=case.boxes).validated()
    avoid = ObstacleAvoidance(robot, case.boxes, CLEARANCE)
    ctx = PlanContext.of(robot, opts, avoid)
    line = np.array(joint_line(case.q_start, case.q_goal, ctx.bounds.step))

    def problem(rows):
        motion = ScrewMotion.between(robot.fk(case.q_start), case.T_goal)
        b = ctx.bounds
        return PathProblem(
            robot, motion, case.T_goal, b.lower, b.upper, b.step, ctx.row, row_constraints=rows
        )

    scaled = problem(lambda q, dq: ctx.row.inequalities(q, margin_scale(dq, ctx.bounds.step)))
    full = problem(lambda q, dq: ctx.row.inequalities(q))
    assert verify_rows(scaled, line) is not None
    assert verify_rows(full, line) is None


@pytest.mark.slow
@pytest.mark.parametrize("arm", sorted(FOREARM))
def test_no_detour_is_taken_where_a_near_path_exists(arm):
    robot = _robot(arm)
    for case in forearm_cases(robot, arm, 3):
        res = sq.plan(robot, case.q_start, case.T_goal, obstacles=case.boxes)
        assert res.success, res.message
        T0 = robot.fk(case.q_start)
        poses = np.stack([robot.fk(q) for q in res.q])
        position, orientation = screw_deviation(poses, T0, case.T_goal)
        assert position <= max(2 * case.reference[0], 0.01)
        assert orientation <= max(2 * case.reference[1], 0.1)
        avoid = ObstacleAvoidance(robot, case.boxes, CLEARANCE)
        assert avoid.path_clearance(res.q).per_row.min() >= CLEARANCE - CLEARANCE_TOLERANCE
        assert np.all(res.q >= robot.lower) and np.all(res.q <= robot.upper)
