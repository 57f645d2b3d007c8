"""``scenes/baxter_door.xml`` played back: the door's leaf and knob fitted to the hand.

:class:`DoorScene` holds the arm, a door leaf on a vertical hinge (``door_hinge``), a knob
(``knob_hinge``) and its ``handle`` site; it poses the handle for a door state, fits the leaf and
knob angles to a hand pose, and measures how far the hand is from the handle along a path.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from ..errors import UnknownChoiceError
from ..geometry.so3 import rotation_angle
from ..robot import bundled as robots
from .scenes import scene_path

HINGE_JOINT = "door_hinge"
KNOB_JOINT = "knob_hinge"
HANDLE_SITE = "handle"


def pose(R: NDArray, p: Sequence[float]) -> NDArray[np.float64]:
    """The 4x4 transform of rotation ``R`` and translation ``p``."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def _angle_about(axis: NDArray, R: NDArray) -> float:
    """The angle of the rotation about ``axis`` closest to ``R`` (max trace of Rot^T R)."""
    axial = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return math.atan2(float(axis @ axial), float(np.trace(R) - axis @ R @ axis))


class HandleGap(NamedTuple):
    """How far the hand is from the handle along a move, the door fitted to each row.

    Attributes:
        position: The largest hand-to-handle distance (m).
        orientation: The largest angle between the hand's and the handle's frames (rad).
        row: The row of the largest distance.
        door_angle: The fitted leaf angle at the last row (rad).
        knob_angle: The fitted knob turn at the last row (rad).
    """

    position: float
    orientation: float
    row: int
    door_angle: float
    knob_angle: float


class DoorScene:
    """``scenes/baxter_door.xml``: the arm, a door leaf on a vertical hinge, a knob and its handle.

    Args:
        path: The MJCF file.
        arm_joints: The arm's joint names, in the planner's joint order.
        ee_site: The arm's end-effector site.

    Attributes:
        hinge_axis: Unit direction of the leaf's hinge in the world frame.
        hinge_point: A point of the hinge axis (world frame, m).
        T_handle: The handle's pose ``T_world_handle`` with the door closed and the knob at rest.
    """

    def __init__(self, path: str | Path, arm_joints: Sequence[str], ee_site: str) -> None:
        self.path = Path(path)
        self.model = mujoco.MjModel.from_xml_path(str(self.path))
        self.data = mujoco.MjData(self.model)
        self._arm_adr = np.array([self._qpos_adr(j) for j in arm_joints])
        self._ee = self._id(mujoco.mjtObj.mjOBJ_SITE, ee_site, "site")
        self.ee_site = ee_site
        self._handle = self._id(mujoco.mjtObj.mjOBJ_SITE, HANDLE_SITE, "site")
        self._hinge = self._id(mujoco.mjtObj.mjOBJ_JOINT, HINGE_JOINT, "joint")
        self._knob = self._id(mujoco.mjtObj.mjOBJ_JOINT, KNOB_JOINT, "joint")
        self._set(np.zeros(len(self._arm_adr)), 0.0, 0.0)
        self.hinge_axis = self.data.xaxis[self._hinge].copy()
        self.hinge_point = self.data.xanchor[self._hinge].copy()
        self.T_handle = self._site_pose(self._handle)

    def _id(self, kind: mujoco.mjtObj, name: str, what: str) -> int:
        i = mujoco.mj_name2id(self.model, kind, name)
        if i < 0:
            names = [
                mujoco.mj_id2name(self.model, kind, k) for k in range(_count(self.model, kind))
            ]
            raise UnknownChoiceError(f"{what} in {self.path.name}", name, [n for n in names if n])
        return i

    def _qpos_adr(self, joint: str) -> int:
        return int(self.model.jnt_qposadr[self._id(mujoco.mjtObj.mjOBJ_JOINT, joint, "joint")])

    def _site_pose(self, site: int) -> NDArray[np.float64]:
        return pose(self.data.site_xmat[site].reshape(3, 3), self.data.site_xpos[site])

    def _set(self, q_arm: NDArray, door_angle: float, knob_angle: float) -> None:
        """Set the arm, leaf and knob and run MuJoCo's forward kinematics."""
        self.data.qpos[:] = self.model.qpos0
        self.data.qpos[self._arm_adr] = q_arm
        self.data.qpos[self.model.jnt_qposadr[self._hinge]] = door_angle
        self.data.qpos[self.model.jnt_qposadr[self._knob]] = knob_angle
        mujoco.mj_kinematics(self.model, self.data)

    @property
    def door_range(self) -> tuple[float, float] | None:
        """The hinge joint's range (rad), or None if it is unlimited."""
        if not self.model.jnt_limited[self._hinge]:
            return None
        lo, hi = self.model.jnt_range[self._hinge]
        return float(lo), float(hi)

    def handle_pose(self, door_angle: float, knob_angle: float) -> NDArray[np.float64]:
        """``T_world_handle`` with ``door_hinge`` at ``door_angle`` and ``knob_hinge`` at
        ``knob_angle`` (rad), by MuJoCo's forward kinematics."""
        self._set(np.zeros(len(self._arm_adr)), door_angle, knob_angle)
        return self._site_pose(self._handle)

    def qpos(self, q_arm: NDArray, door_angle: float, knob_angle: float) -> NDArray[np.float64]:
        """The scene's full ``qpos`` for an arm configuration and a door state."""
        self._set(q_arm, door_angle, knob_angle)
        return self.data.qpos.copy()

    def hand_pose(self, q_arm: NDArray) -> NDArray[np.float64]:
        """``T_world_ee`` of the scene's arm at ``q_arm`` (MuJoCo forward kinematics)."""
        self._set(q_arm, 0.0, 0.0)
        return self._site_pose(self._ee)

    def fit_door(self, T_world_ee: NDArray) -> tuple[float, float]:
        """The leaf and knob angles that bring the handle closest to the hand at ``T_world_ee``.

        The leaf angle puts the handle on the hinge circle nearest the hand's position: with
        ``r0`` and ``r`` the components of ``p_handle - c`` and ``p_ee - c`` normal to the hinge
        axis ``a`` (c on the axis), ``phi = atan2(a . (r0 x r), r0 . r)``. The knob turn about the
        knob axis ``k`` is then the one whose rotation is closest to ``R_ee R_handle^T`` (largest
        trace of ``Rot(k, kappa)^T R_ee R_handle^T``).

        Returns:
            ``(door_angle, knob_angle)`` (rad).
        """
        a, c = self.hinge_axis, self.hinge_point
        r0 = self.T_handle[:3, 3] - c
        r = T_world_ee[:3, 3] - c
        r0, r = r0 - (r0 @ a) * a, r - (r @ a) * a
        door = math.atan2(float(a @ np.cross(r0, r)), float(r0 @ r))
        T0 = self.handle_pose(door, 0.0)
        k = self.data.xaxis[self._knob]
        knob = _angle_about(k, T_world_ee[:3, :3] @ T0[:3, :3].T)
        return door, knob

    def handle_gap(self, q: NDArray) -> HandleGap:
        """Play the rows ``q`` (N, n) in the scene, fit the door to each, return the worst gap."""
        gaps, angles = [], []
        for q_row in np.atleast_2d(q):
            T_ee = self.hand_pose(q_row)
            door, knob = self.fit_door(T_ee)
            T_h = self.handle_pose(door, knob)
            gaps.append(
                (
                    float(np.linalg.norm(T_ee[:3, 3] - T_h[:3, 3])),
                    float(rotation_angle(T_ee[:3, :3].T @ T_h[:3, :3])),
                )
            )
            angles.append((door, knob))
        g = np.array(gaps)
        worst = int(np.argmax(g[:, 0]))
        return HandleGap(float(g[:, 0].max()), float(g[:, 1].max()), worst, *angles[-1])


def _count(model: mujoco.MjModel, kind: mujoco.mjtObj) -> int:
    return {mujoco.mjtObj.mjOBJ_SITE: model.nsite, mujoco.mjtObj.mjOBJ_JOINT: model.njnt}[kind]


def default_scene(robot=None) -> DoorScene:
    """``scenes/baxter_door.xml`` with the joints and end-effector site of ``robot`` (Baxter)."""
    robot = robot or robots.baxter()
    return DoorScene(scene_path("baxter_door.xml"), robot.names, robot.ee_site)


def door_qpos(scene: DoorScene, moves: Sequence[str], q: NDArray) -> NDArray[np.float64]:
    """The scene's ``qpos`` for arm configurations ``q`` (m, 7), each in the named move: the
    door closed during ``approach``, else fitted to the hand."""
    rows = []
    for move, row in zip(moves, q, strict=True):
        door, knob = (0.0, 0.0) if move == "approach" else scene.fit_door(scene.hand_pose(row))
        rows.append(scene.qpos(row, door, knob))
    return np.array(rows)
