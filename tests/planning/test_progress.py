"""Tests of plan's progress argument: checked first, called after each goal and while tracking."""

from __future__ import annotations

import numpy as np
import pytest

from sclerp_qp import PlanOptions, Progress, plan, plan_sequence, robots
from sclerp_qp.errors import InvalidInputError, UnknownChoiceError


@pytest.mark.parametrize("call", [plan, plan_sequence])
def test_progress_must_be_callable_or_none_and_is_checked_before_planning(call):
    arm = robots.scara()
    q0 = np.array([0.0, 0.0, 0.1, 0.0])
    goal = arm.fk(np.array([0.3, 0.4, 0.1, 0.2]))
    goals = goal if call is plan else [goal]
    with pytest.raises(InvalidInputError, match=r"progress must be None or a callable.*got 3"):
        call(arm, q0, goals, progress=3)
    with pytest.raises(InvalidInputError, match="progress must be None"):
        call(arm, q0 + 100.0, goals, progress="x")  # before the start is even looked at
    assert call(arm, q0, goals, progress=None)


def test_progress_is_no_plan_option():
    assert "progress" not in PlanOptions.__dataclass_fields__
    with pytest.raises(TypeError):
        PlanOptions(progress=print)  # type: ignore[call-arg]
    with pytest.raises(UnknownChoiceError, match="unknown option 'progres'"):
        plan(robots.scara(), np.array([0.0, 0.0, 0.1, 0.0]), np.eye(4), progres=print)


def test_plan_sequence_reports_each_goal_and_the_tracking():
    arm = robots.scara()
    q0 = np.array([0.0, 0.0, 0.1, 0.0])
    goals = [arm.fk(np.array([0.3, 0.4, 0.1, 0.2])), arm.fk(np.array([0.6, -0.2, 0.15, 0.5]))]
    seen: list[Progress] = []
    results = plan_sequence(arm, q0, goals, progress=seen.append)
    assert all(isinstance(p, Progress) and 0.0 <= p.fraction <= 1.0 for p in seen)
    ends = [p for p in seen if ":" not in p.stage]
    assert ends == [Progress("goal 1/2", 0.5), Progress("goal 2/2", 1.0)]
    tracking = [p for p in seen if p.stage.endswith(": screw")]
    assert tracking and {p.stage for p in tracking} == {"goal 1/2: screw", "goal 2/2: screw"}
    assert all(p.fraction <= 0.5 for p in tracking if p.stage.startswith("goal 1/2"))
    rows = sum(r.rows for r in results)
    assert len(tracking) <= rows  # at most once a percent of tau, never every QP solve
    silent = plan_sequence(arm, q0, goals)
    for a, b in zip(results, silent, strict=True):
        np.testing.assert_array_equal(a.q, b.q)


def test_plan_reports_tau_of_the_screw():
    arm = robots.scara()
    q0 = np.array([0.0, 0.0, 0.1, 0.0])
    seen: list[Progress] = []
    plan(arm, q0, arm.fk(np.array([0.3, 0.4, 0.1, 0.2])), progress=seen.append)
    fractions = [p.fraction for p in seen]
    assert seen and all(p.stage == "screw" for p in seen)
    assert fractions == sorted(fractions) and fractions[-1] < 1.0
