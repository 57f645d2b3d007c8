"""The user's own mink tasks and limits in the qp planner (issue 9): honoured on every row."""

from __future__ import annotations

import mink
import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.apps.bench.cases import make_cases

Q_START = np.array([0.3, -0.5, 0.2, 1.2, 0.1, 0.4, 0.0])


def _reached(robot, res, T_goal):
    T = robot.fk(res.q[-1])
    return bool(np.linalg.norm(T[:3, 3] - T_goal[:3, 3]) <= 1e-4)


class ElbowAbove(mink.Limit):
    """A user limit: joint ``e1`` may not go below ``floor`` (a half-space on q, dt = 1)."""

    def __init__(self, model, floor: float) -> None:
        self.index = model.joint("e1").dofadr[0]
        self.qadr = model.joint("e1").qposadr[0]
        self.nv = model.nv
        self.floor = floor

    def compute_qp_inequalities(self, configuration, dt):
        G = np.zeros((1, self.nv))
        G[0, self.index] = -1.0  # -(q + v) <= -floor
        h = np.array([configuration.q[self.qadr] - self.floor])
        return mink.Constraint(G=G, h=h)


def test_a_user_velocity_limit_bounds_that_joint_every_row(baxter):
    T_goal = baxter.fk(Q_START + 0.3)
    slow = mink.VelocityLimit(baxter.model, {"e1": 0.003})
    res = sq.plan(baxter, Q_START, T_goal, limits=[slow])
    assert res.success and _reached(baxter, res, T_goal)
    e1 = baxter.names.index("e1")
    assert np.abs(np.diff(res.q[:, e1])).max() <= 0.003 + 1e-9
    free = sq.plan(baxter, Q_START, T_goal)
    assert np.abs(np.diff(free.q[:, e1])).max() > 0.003  # the limit binds


def test_a_user_limit_subclass_is_honoured_on_every_row(baxter):
    q_goal = Q_START.copy()
    q_goal[3] = 0.9  # e1 goes down from 1.2 to 0.9
    T_goal = baxter.fk(q_goal)
    res = sq.plan(baxter, Q_START, T_goal, limits=[ElbowAbove(baxter.model, 0.8)])
    e1 = baxter.names.index("e1")
    assert res.q[:, e1].min() >= 0.8 - 1e-9
    assert res.success and _reached(baxter, res, T_goal)


def test_a_user_posture_task_changes_the_path_and_still_reaches(baxter):
    T_goal = baxter.fk(Q_START + 0.3)
    elbow = mink.PostureTask(baxter.model, cost=np.full(baxter.n, 1e-2))
    elbow.set_target(np.array([0.0, -0.5, 1.5, 1.5, 0.0, 0.5, 0.0]))
    res = sq.plan(baxter, Q_START, T_goal, tasks=[elbow])
    free = sq.plan(baxter, Q_START, T_goal)
    assert res.success and _reached(baxter, res, T_goal)
    assert np.abs(res.q[-1] - free.q[-1]).max() > 1e-3  # the redundancy went elsewhere


def test_user_limits_hold_during_a_repair():
    robot = sq.robots.panda()
    case = make_cases(robot, "panda", "global", 1)[0]
    slow = mink.VelocityLimit(robot.model, {robot.names[0]: 0.05})
    res = sq.plan(robot, case.q_start, case.T_goal, limits=[slow])
    assert res.repair is not sq.Repair.NONE
    assert np.abs(np.diff(res.q[:, 0])).max() <= 0.05 + 1e-9
    assert res.repair is not sq.Repair.JOINT_SPACE  # a joint line would ignore the user's limit


def test_a_limit_that_makes_the_goal_unreachable_is_a_status(baxter):
    q_goal = Q_START.copy()
    q_goal[3] = 0.5
    res = sq.plan(baxter, Q_START, baxter.fk(q_goal), limits=[ElbowAbove(baxter.model, 1.1)])
    assert not res.success and res.status is not sq.Status.REACHED
    e1 = baxter.names.index("e1")
    assert res.q[:, e1].min() >= 1.1 - 1e-9
    assert res.message


def test_the_door_scene_robot_plans_with_its_door_joints_frozen():
    robot = sq.Robot.from_mjcf("scenes/baxter_door.xml", ee_site="ee")
    assert robot.model.nq > robot.n
    T_goal = robot.fk(Q_START + 0.2)
    res = sq.plan(robot, Q_START, T_goal)
    assert res.success and _reached(robot, res, T_goal)


def test_tasks_and_limits_must_be_mink_objects(baxter):
    with pytest.raises(sq.InvalidInputError, match=r"mink\.Limit"):
        sq.plan(baxter, Q_START, baxter.fk(Q_START), limits=[lambda q: None])
    with pytest.raises(sq.InvalidInputError, match=r"mink\.Task"):
        sq.plan(baxter, Q_START, baxter.fk(Q_START), tasks=mink.PostureTask(baxter.model, 1.0))
