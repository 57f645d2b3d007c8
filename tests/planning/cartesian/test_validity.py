"""CppFlow's criteria, each on its own: a valid path, then one criterion broken at a time."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.planning.cartesian.validity import path_validity


@pytest.fixture(scope="module")
def valid(torm_panda, one_cube):
    poses = one_cube.poses[:40]
    result = sq.plan_path(torm_panda, poses, obstacles=one_cube.obstacles, clearance=0.0)
    assert result.success
    return result.waypoint_q, poses


def test_a_planned_path_is_valid(torm_panda, one_cube, valid):
    q, poses = valid
    v = path_validity(torm_panda, q, poses, one_cube.obstacles)
    assert v.valid and v.failed() == ()
    assert [c.name for c in v.criteria] == [
        "position", "orientation", "mjac_revolute", "mjac_prismatic", "limits",
        "self_collision", "environment_collision",
    ]  # fmt: skip
    assert v["environment_collision"].value > 0.0 and v["mjac_revolute"].value < math.radians(7)


def test_each_criterion_fails_alone(torm_panda, one_cube, valid):
    q, poses = valid
    moved = poses.copy()
    moved[5, 0, 3] += 2e-4  # 0.2 mm off at waypoint 5
    v = path_validity(torm_panda, q, moved, one_cube.obstacles)
    assert v.failed() == ("position",) and v["position"].where == 5

    jump = q.copy()
    jump[12:, 0] += math.radians(8.0)  # joint 1 jumps 8° from waypoint 11 to 12
    v = path_validity(torm_panda, jump, poses, one_cube.obstacles)
    assert "mjac_revolute" in v.failed()
    assert v["mjac_revolute"].where == 12 and v["mjac_revolute"].detail == "joint1"

    out = q.copy()
    out[3, 3] = torm_panda.upper[3] + 0.01
    v = path_validity(torm_panda, out, poses, one_cube.obstacles)
    assert "limits" in v.failed() and v["limits"].detail == "joint4"


def test_wrapped_joint_changes_count_as_cppflow_counts_them(torm_panda, valid):
    q, poses = valid
    v = path_validity(torm_panda, q, poses)
    assert v["mjac_revolute"].value == pytest.approx(np.abs(np.diff(q, axis=0)).max())


def test_a_colliding_path_fails_the_environment_criterion(torm_panda, one_cube, valid):
    q, poses = valid
    box = one_cube.boxes[0]
    v = path_validity(torm_panda, q, poses, [sq.Box(box.center, (0.3, 0.3, 0.3))])
    assert "environment_collision" in v.failed() and v["environment_collision"].value < 0.0
