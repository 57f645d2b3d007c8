"""CppFlow's validity of a Cartesian path, each criterion on its own.

CppFlow (Morgan et al.; ``scripts/evaluate.py`` and ``cppflow/data_types.py`` of
github.com/jstmn/cppflow) calls a plan of waypoint configurations valid when

- every waypoint's position error is below 0.01 cm and its orientation error below 0.1°;
- *mjac*, the largest change of a revolute joint between consecutive waypoints (wrapped to
  ±π), is below 7°, and of a prismatic joint below 2 cm;
- no waypoint configuration leaves the joint limits;
- no waypoint configuration collides with itself or the environment.

:func:`path_validity` checks exactly these on the waypoints' configurations (not on any rows in
between, which CppFlow's plans do not have), every figure by MuJoCo: forward kinematics, and the
signed distance ``mj_geomDistance`` of every watched geom pair (robot-obstacle and non-adjacent
robot-robot pairs, as :class:`~sclerp_qp.ik.collision.ObstacleAvoidance` watches them; a static
geom of the robot's own model, such as a fixed base, counts as self-collision). CppFlow checks
collisions on meshes with klampt; this checks the robot model's geoms (for the TORM Panda jrl's
capsules, what CppFlow's optimiser uses), so *collision* means a negative distance between them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...geometry.so3 import rotation_angle
from ...ik.collision import ObstacleAvoidance
from ...robot.obstacles import Obstacle, check_obstacles

POSITION = 1e-4
"""CppFlow's waypoint position bound (m): 0.01 cm."""

ORIENTATION = math.radians(0.1)
"""CppFlow's waypoint orientation bound (rad): 0.1°."""

MJAC_REVOLUTE = math.radians(7.0)
"""CppFlow's mjac bound for revolute joints (rad): 7°."""

MJAC_PRISMATIC = 0.02
"""CppFlow's mjac bound for prismatic joints (m): 2 cm."""

_FAR = 10.0


class Criterion(NamedTuple):
    """One criterion of validity.

    Attributes:
        name: ``"position"``, ``"orientation"``, ``"mjac_revolute"``, ``"mjac_prismatic"``,
            ``"limits"``, ``"self_collision"`` or ``"environment_collision"``.
        holds: Whether it holds.
        value: The measured figure: the largest error or change (m or rad), the largest limit
            excursion (rad or m), or the smallest distance (m; inf without pairs).
        bound: The figure's bound (strict for errors and mjac; 0 for limits and distances).
        where: The waypoint of the worst figure (for mjac: the second of the two), or -1.
        detail: What is worst (a joint name, a geom pair), or "".
    """

    name: str
    holds: bool
    value: float
    bound: float
    where: int
    detail: str


class PathValidity(NamedTuple):
    """CppFlow's criteria of a path, each measured.

    Attributes:
        criteria: One :class:`Criterion` each, in the order of the module docstring.
    """

    criteria: tuple[Criterion, ...]

    @property
    def valid(self) -> bool:
        """True if every criterion holds."""
        return all(c.holds for c in self.criteria)

    def __getitem__(self, name: str) -> Criterion:  # type: ignore[override]
        for c in self.criteria:
            if c.name == name:
                return c
        raise KeyError(name)

    def failed(self) -> tuple[str, ...]:
        """The names of the criteria that do not hold."""
        return tuple(c.name for c in self.criteria if not c.holds)


def path_validity(
    robot,
    q: ArrayLike,
    poses: ArrayLike,
    obstacles: Sequence[Obstacle | str] = (),
) -> PathValidity:
    """Check CppFlow's criteria on the waypoint configurations ``q`` (N, n) of ``poses``.

    Args:
        robot: The :class:`~sclerp_qp.Robot`.
        q: (N, n) one configuration a waypoint (e.g. ``PathResult.waypoint_q``).
        poses: (N, 4, 4) the waypoints ``T_world_ee``.
        obstacles: As in :func:`~sclerp_qp.plan`; self-collision is checked with them.
    """
    Q = np.asarray(q, dtype=float)
    T = np.asarray(poses, dtype=float)
    P = np.array([robot.kinematics(row)[0] for row in Q])
    dp = np.linalg.norm(P[:, :3, 3] - T[:, :3, 3], axis=1)
    dw = rotation_angle(np.swapaxes(P[:, :3, :3], 1, 2) @ T[:, :3, :3])
    criteria = [
        _below("position", dp, POSITION, ""),
        _below("orientation", dw, ORIENTATION, ""),
    ]
    change = np.diff(Q, axis=0)
    revolute = np.array([t == "revolute" for t in robot.joint_types])
    wrapped = np.abs(np.remainder(change[:, revolute] + np.pi, 2.0 * np.pi) - np.pi)
    criteria.append(_mjac("mjac_revolute", wrapped, MJAC_REVOLUTE, np.array(robot.names)[revolute]))
    criteria.append(
        _mjac("mjac_prismatic", np.abs(change[:, ~revolute]), MJAC_PRISMATIC,
              np.array(robot.names)[~revolute])
    )  # fmt: skip
    excess = np.maximum(robot.lower - Q, 0.0) + np.maximum(Q - robot.upper, 0.0)
    i, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
    criteria.append(
        Criterion("limits", bool(excess.max() <= 0.0), float(excess.max()), 0.0,
                  int(i) if excess.max() > 0 else -1,
                  robot.names[j] if excess.max() > 0 else "")
    )  # fmt: skip
    criteria += _collisions(robot, Q, obstacles)
    return PathValidity(tuple(criteria))


def _below(name: str, values: NDArray, bound: float, detail: str) -> Criterion:
    k = int(np.argmax(values))
    return Criterion(name, bool(values.max() < bound), float(values.max()), bound, k, detail)


def _mjac(name: str, moves: NDArray, bound: float, names: NDArray) -> Criterion:
    if moves.size == 0:
        return Criterion(name, True, 0.0, bound, -1, "")
    i, j = np.unravel_index(int(np.argmax(moves)), moves.shape)
    worst = float(moves[i, j])
    return Criterion(name, worst < bound, worst, bound, int(i) + 1, str(names[j]))


def _collisions(robot, Q: NDArray, obstacles: Sequence[Obstacle | str]) -> list[Criterion]:
    """The smallest self and environment distances over the waypoints, by ``mj_geomDistance``
    on the pairs an ObstacleAvoidance watches (with or without obstacles)."""
    avoid = ObstacleAvoidance(robot, check_obstacles(tuple(obstacles)), clearance=0.0)
    m, d = avoid.model, avoid.data
    own = {robot.model.geom(g).name for g in range(robot.model.ngeom)}
    pairs = [(int(a), int(b), m.geom(int(b)).name in own) for a, b in avoid.obstacle_pairs]
    pairs += [(int(a), int(b), True) for a, b in avoid.self_pairs]
    best = {True: (np.inf, -1, ""), False: (np.inf, -1, "")}
    qpos = np.array([m.joint(name).qposadr[0] for name in robot.names])
    for i, q in enumerate(Q):
        d.qpos[qpos] = q
        mujoco.mj_kinematics(m, d)
        for a, b, own_pair in pairs:
            dist = float(mujoco.mj_geomDistance(m, d, a, b, _FAR, None))
            if dist < best[own_pair][0]:
                best[own_pair] = (dist, i, f"{m.geom(a).name} / {m.geom(b).name}")
    out = []
    for own_pair, name in ((True, "self_collision"), (False, "environment_collision")):
        dist, i, detail = best[own_pair]
        out.append(Criterion(name, bool(dist > 0.0), dist, 0.0, i, detail))
    return out
