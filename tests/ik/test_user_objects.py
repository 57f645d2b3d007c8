"""The user's mink tasks and limits are checked against the robot's model before any row."""

from __future__ import annotations

import pickle

import mink
import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.ik.row_qp import RowQP

BAXTER = sq.robots.baxter()
SCARA = sq.robots.scara()
PANDA = sq.robots.panda()
Q0 = np.zeros(7)
T_GOAL = BAXTER.fk(np.full(7, 0.1))


def _posture(robot: sq.Robot) -> mink.PostureTask:
    task = mink.PostureTask(robot.model, 1e-3)
    task.set_target(robot.configuration(robot.q_home).q)
    return task


def _frame(name: str, kind: str) -> mink.FrameTask:
    task = mink.FrameTask(name, kind, 1.0, 1.0)
    task.set_target(mink.SE3.identity())
    return task


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (
            {"limits": [mink.ConfigurationLimit(PANDA.model)]},
            r"limits\[0\] \(ConfigurationLimit\) was built on another model \(nq = 7, joints "
            r"joint1.*than the robot's \(nq = 7, joints s0",
        ),
        (
            {"tasks": [_posture(SCARA)]},
            r"tasks\[0\] \(PostureTask\) was built on a model with nq = 4, the robot's has 7",
        ),
        (
            {"tasks": [_posture(BAXTER), mink.PostureTask(BAXTER.model, 1.0)]},
            r"tasks\[1\] \(PostureTask\) has no target: call its set_target",
        ),
        (
            {"tasks": [mink.FrameTask(BAXTER.ee_site, "site", 1.0, 1.0)]},
            r"tasks\[0\] \(FrameTask\) has no target",
        ),
        (
            {"limits": [mink.VelocityLimit(SCARA.model, {SCARA.names[0]: 0.1})]},
            r"limits\[0\] \(VelocityLimit\): .* G of shape \(2, 4\) .* nv = 7",
        ),
    ],
)
def test_a_mink_object_of_another_model_or_without_a_target_is_refused(options, message):
    with pytest.raises(sq.InvalidInputError, match=message):
        sq.plan(BAXTER, Q0, T_GOAL, **options)


def test_a_frame_task_on_a_frame_the_model_lacks_lists_its_frames():
    with pytest.raises(sq.UnknownChoiceError, match=r"unknown body of tasks\[0\] \(FrameTask\)"):
        sq.plan(BAXTER, Q0, T_GOAL, tasks=[_frame("hand", "body")])
    with pytest.raises(sq.UnknownChoiceError, match=r"valid choices: .*e1_link.*w2_link"):
        sq.plan(BAXTER, Q0, T_GOAL, tasks=[_frame("hand", "body")])


def test_plan_many_refuses_them_before_any_job():
    with pytest.raises(sq.InvalidInputError, match="has no target"):
        sq.plan_many(
            BAXTER, [(Q0, T_GOAL)] * 3, backend="serial", tasks=[mink.PostureTask(BAXTER.model, 1)]
        )


def test_the_robots_own_objects_pass_and_so_do_their_pickled_copies():
    limit = mink.ConfigurationLimit(BAXTER.model)
    tasks = [_posture(BAXTER), _frame("w2_link", "body")]
    RowQP(BAXTER, tasks=tasks, limits=[limit])
    robot, copied, limits = pickle.loads(pickle.dumps((BAXTER, tasks, [limit])))
    assert limits[0].model is not robot.model  # another object, the same model
    RowQP(robot, tasks=copied, limits=limits)
