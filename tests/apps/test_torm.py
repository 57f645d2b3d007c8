"""The TORM problems and their Panda: frames, offsets, boxes, the capsule scene."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sclerp_qp.apps.panda_scene import MENAGERIE_PANDA, panda_capsules_mjcf
from sclerp_qp.apps.scenes import scene_path, scenes_dir
from sclerp_qp.apps.torm import BASE_GEOM, TORM_PROBLEMS, torm_problem, torm_robot
from sclerp_qp.errors import UnknownChoiceError


def _rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = (f(a) for a in (roll, pitch, yaw) for f in (math.cos, math.sin))
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _urdf_hand(q: np.ndarray) -> np.ndarray:
    """panda_hand by the joint origins of jrl's panda_arm_hand_formatted.urdf (xyz, rpy)."""
    h = 1.57079632679
    origins = [
        ((0, 0, 0.333), (0, 0, 0)),
        ((0, 0, 0), (-h, 0, 0)),
        ((0, -0.316, 0), (h, 0, 0)),
        ((0.0825, 0, 0), (h, 0, 0)),
        ((-0.0825, 0.384, 0), (-h, 0, 0)),
        ((0, 0, 0), (h, 0, 0)),
        ((0.088, 0, 0), (h, 0, 0)),
    ]
    T = np.eye(4)
    for (xyz, rpy), angle in zip(origins, q, strict=True):
        step = np.eye(4)
        step[:3, :3] = _rpy(*rpy) @ _rpy(0, 0, angle)
        step[:3, 3] = xyz
        T = T @ step
    flange = np.eye(4)
    flange[:3, :3] = _rpy(0, 0, -0.785398163397)
    flange[2, 3] = 0.107  # panda_joint8 (0.107 along z), then panda_hand_joint (-45° about z)
    return T @ flange


def test_the_hand_is_the_urdfs_panda_hand():
    robot = torm_robot()
    rng = np.random.default_rng(0)
    for q in rng.uniform(robot.lower, robot.upper, (50, 7)):
        T, U = robot.fk(q), _urdf_hand(q)
        assert np.abs(T[:3, 3] - U[:3, 3]).max() < 1e-9
        assert np.abs(T[:3, :3] - U[:3, :3]).max() < 1e-7  # Menagerie's 7-digit quaternion
    assert robot.names == tuple(b.joint for b in MENAGERIE_PANDA if b.joint)


def test_the_committed_scene_is_the_generated_one():
    assert scene_path("panda_capsules.xml").read_text() == panda_capsules_mjcf(scenes_dir())


@pytest.mark.parametrize("name", TORM_PROBLEMS)
def test_problems_are_cppflows_paths_with_their_offsets(name):
    problem = torm_problem(name)
    assert problem.poses.shape == (200, 4, 4)
    start, end = problem.poses[0, :3, 3], problem.poses[-1, :3, 3]
    # every path is the CSV's 0.9 m line along -x, shifted by path_xyz_offset
    assert np.isclose(start[0], 0.45) and np.isclose(end[0], -0.45)
    assert np.allclose(start[1:], problem.poses[:, :3, 3].mean(axis=0)[1:])
    assert problem.obstacles[0] == BASE_GEOM and problem.obstacles[1:] == problem.boxes
    steps = np.linalg.norm(np.diff(problem.poses[:, :3, 3], axis=0), axis=1)
    assert np.allclose(steps, 0.9 / 199, atol=1e-6)


def test_flappy_birds_boxes_leave_a_gap():
    boxes = torm_problem("flappy_bird").boxes
    top, bottom = sorted(boxes, key=lambda b: -b.center[2])
    gap = (top.center[2] - top.half_sizes[2]) - (bottom.center[2] + bottom.half_sizes[2])
    assert np.isclose(gap, 0.2)  # z from 0.65 to 0.85 between the two 0.3 m boxes


def test_an_unknown_problem_lists_the_known():
    with pytest.raises(UnknownChoiceError, match="flappy_bird"):
        torm_problem("3cubes")
