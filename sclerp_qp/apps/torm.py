"""The TORM Cartesian-path problems on the Franka Panda, as CppFlow ships them.

Three problems (``1cube``, ``2cubes``, ``flappy_bird``): 200 waypoints of the hand along a 0.9 m
line at a fixed orientation, past axis-aligned boxes. The data is in ``scenes/torm/`` (CppFlow's
and jrl's, MIT; see its NOTICE): ``problems.json`` (offsets and boxes of
``cppflow/problems/panda__<name>.yaml``), the paths ``<name>.csv`` (``index,x,y,z,qw,qx,qy,qz``)
and the capsules of ``scenes/panda_capsules.xml`` (:mod:`.panda_scene`).

World frames as CppFlow builds them: waypoint i is at the CSV point plus ``path_xyz_offset``
with the rotation ``R(q_i) · path_R_offset``; a box is its centre plus ``obstacle_xyz_offset``
and its full sizes. The Panda's base ``link0`` is fixed, so it takes part as a static geom
(``"link0_capsule"`` in :attr:`TormProblem.obstacles`): CppFlow checks it against the hand and
the forearm like any other link.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import UnknownChoiceError
from ..robot.obstacles import Box
from ..robot.robot import Robot
from .panda_scene import EE_SITE, SCENE_FILE
from .pose_file import read_poses
from .scenes import scene_path, scenes_dir

TORM_PROBLEMS = ("1cube", "2cubes", "flappy_bird")
"""The TORM Panda problems of CppFlow's paper."""

BASE_GEOM = "link0_capsule"
"""The Panda base's capsule: a static geom of the scene, avoided like the boxes."""


class TormProblem(NamedTuple):
    """One TORM problem.

    Attributes:
        name: ``"1cube"``, ``"2cubes"`` or ``"flappy_bird"``.
        poses: (N, 4, 4) the waypoints ``T_world_hand``.
        boxes: The boxes, base frame.
        obstacles: ``(BASE_GEOM, *boxes)``, the obstacles to plan against.
    """

    name: str
    poses: NDArray[np.float64]
    boxes: tuple[Box, ...]
    obstacles: tuple[Box | str, ...]


def torm_robot() -> Robot:
    """The Panda of the problems: ``scenes/panda_capsules.xml``, end effector ``hand``."""
    return Robot.from_mjcf(scene_path(SCENE_FILE), ee_site=EE_SITE)


def torm_problem(name: str, folder: str | Path | None = None) -> TormProblem:
    """Load a problem from ``scenes/torm/`` (or ``folder``).

    Raises:
        UnknownChoiceError: A name not in :data:`TORM_PROBLEMS`.
    """
    if name not in TORM_PROBLEMS:
        raise UnknownChoiceError("TORM problem", name, TORM_PROBLEMS)
    root = scenes_dir() / "torm" if folder is None else Path(folder)
    spec = json.loads((root / "problems.json").read_text())["problems"][name]
    poses = read_poses(root / spec["path"])
    poses[:, :3, 3] += np.asarray(spec["path_xyz_offset"], dtype=float)
    poses[:, :3, :3] = poses[:, :3, :3] @ np.asarray(spec["path_R_offset"], dtype=float)
    shift = np.asarray(spec["obstacle_xyz_offset"], dtype=float)
    boxes = tuple(
        Box(
            center=tuple(np.array([b["x"], b["y"], b["z"]]) + shift),
            half_sizes=(b["size_x"] / 2, b["size_y"] / 2, b["size_z"] / 2),
            name=f"box{i}",
        )
        for i, b in enumerate(spec["obstacles"])
    )
    return TormProblem(name, poses, boxes, (BASE_GEOM, *boxes))
