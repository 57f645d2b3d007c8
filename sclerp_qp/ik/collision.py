r"""Collision avoidance: the clearance rows of the QP at a configuration, and path clearance.

A robot geom ``a`` and an obstacle geom ``b`` at signed distance ``d`` (MuJoCo's
``mj_geomDistance``, negative when they overlap) with witness points ``p_a``, ``p_b`` and unit
normal ``n = (p_b - p_a) / |p_b - p_a|`` move apart at the rate ``n^T (J_b - J_a) dq``, where
``J_a``, ``J_b`` are the translational Jacobians of the witness points (world axes, the robot's dof
columns; ``J_b = 0`` for a static obstacle). Keeping ``d`` at least the clearance ``c`` to first
order, with a gain ``0 < k <= 1`` that lets the gap close only gradually, is the row

.. math::

    n^T (J_a - J_b)\, dq \le k (d - c),

mink's ``CollisionAvoidanceLimit`` for the displacement ``dq`` of one QP (no ``dt``). A pair that
already overlaps (``d < 0``) gets ``n^T (J_a - J_b) dq <= 0`` instead: it may not sink deeper, and
``dq = 0`` keeps the QP feasible. Rows are built only for pairs closer than ``margin``; a
bounding-sphere test skips the rest before the distance query. A static geom of the robot's own
base (on the parent body of a robot geom's body, or on a body the model excludes from it) is not
an obstacle to that geom. Self-collision rows are added for
pairs of robot geoms on bodies that are neither the same nor parent and child, and that the model
does not exclude (``<contact><exclude>``) or, in a model without exclusions, that do not already
touch at the home configuration (links meeting at a joint).

Frames: every obstacle is given in the world (base) frame in metres, like ``T_world_ee``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidInputError, UnknownChoiceError
from ..robot.obstacles import SCENE, Obstacle, add_obstacles, check_obstacles
from ..robot.robot import Robot

CLEARANCE_TOLERANCE = 1e-4
"""A row closer to an obstacle than ``clearance - CLEARANCE_TOLERANCE`` (m) collides."""

SAFETY_MARGIN = 2e-3
"""The rows keep this much (m) beyond the clearance: a row moves each joint by up to
``max_step``, and the linearised distance misses second-order terms of that size (a link turning
towards an obstacle while it slides along it)."""

BLOCKING_DISTANCE = SAFETY_MARGIN + 3e-3
"""A path that stops short of the goal within ``clearance + BLOCKING_DISTANCE`` (m) of an
obstacle is blocked by it."""

WATCH_DISTANCE = 0.1
"""Pairs farther apart than this (m) give no row (unless the clearance asks for more)."""

_FAR = 1e3
_PROBE = "sclerp_qp_probe"


# --- distances and the QP rows --------------------------------------------------------------------


class GeomDistance(NamedTuple):
    """The signed distance between a robot geom and an obstacle geom at one row.

    Attributes:
        distance: Signed distance (m), negative when they overlap.
        robot_geom: Name of the robot geom.
        obstacle: Name of the obstacle geom.
    """

    distance: float
    robot_geom: str
    obstacle: str


class PathClearance(NamedTuple):
    """Robot-obstacle clearance along a path, recomputed with ``mj_geomDistance`` on every row.

    Attributes:
        per_row: (N,) the smallest robot-obstacle distance of each row (m).
        closest: The closest pair on each row.
    """

    per_row: NDArray[np.float64]
    closest: tuple[GeomDistance, ...]

    @property
    def minimum(self) -> GeomDistance:
        """The closest pair over the whole path."""
        return self.closest[int(np.argmin(self.per_row))]

    @property
    def worst_row(self) -> int:
        """The row of :attr:`minimum`."""
        return int(np.argmin(self.per_row))


class ObstacleAvoidance:
    """The clearance rows ``G dq <= h`` of the QP at a configuration, and path clearance.

    Works on its own MuJoCo model: the robot's model with the primitives added to the world body,
    and its own ``MjData``, so the robot's kinematics are untouched. Use it as
    ``PlanOptions.constraints``; ``plan(..., obstacles=...)`` builds one.

    Attributes:
        model: The planning model (robot, scene and primitive obstacles).
        clearance: The distance (m) every robot geom keeps from every obstacle.
        gain: The fraction of the gap ``d - clearance - safety`` one QP step may close.
        safety: The rows' extra distance beyond ``clearance`` (m), :data:`SAFETY_MARGIN`.
        margin: Pairs farther apart than this (m) give no row.
        obstacle_names: The obstacle geoms, in order.
        robot_geoms: The robot's collision geoms.
        joint_names: The robot's joints, the columns of the rows.
    """

    def __init__(
        self,
        robot: Robot,
        obstacles: Sequence[Obstacle | str],
        clearance: float = 0.01,
        gain: float = 0.5,
        safety: float = SAFETY_MARGIN,
        margin: float | None = None,
        self_collision: bool = True,
    ) -> None:
        """Build the planning model and the geom pairs.

        Args:
            robot: The robot; its ``spec`` is copied and extended.
            obstacles: Primitives, names of static geoms already in the robot's model (e.g.
                ``"door_leaf"``), or :data:`SCENE` for all of them.
            clearance: The distance to keep (m), >= 0.
            gain: Gap fraction per step, in (0, 1].
            safety: Extra distance the rows keep (m), >= 0.
            margin: Distance (m) beyond which a pair is ignored, more than ``clearance + safety``;
                None: :data:`WATCH_DISTANCE`, or ``clearance + safety`` + 5 cm if that is more.
            self_collision: Also keep non-adjacent robot links ``clearance`` apart.

        Raises:
            InvalidObstacleError: Bad obstacles, or an obstacle name clashing with a geom.
            UnknownChoiceError: A geom name that is not a static geom of the model.
            InvalidInputError: A robot without a MuJoCo spec, or bad clearance, gain, margin.
        """
        if not isinstance(robot, Robot):
            raise InvalidInputError(
                f"obstacles need a sclerp_qp.Robot (a MuJoCo model), got {type(robot).__name__}"
            )
        if not (math.isfinite(clearance) and clearance >= 0.0):
            raise InvalidInputError(f"clearance must be >= 0 (m), got {clearance!r}")
        if not (0.0 < gain <= 1.0):
            raise InvalidInputError(f"gain must be in (0, 1], got {gain!r}")
        if not (math.isfinite(safety) and safety >= 0.0):
            raise InvalidInputError(f"safety must be >= 0 (m), got {safety!r}")
        if margin is None:
            margin = max(WATCH_DISTANCE, clearance + safety + 0.05)
        if not (math.isfinite(margin) and margin > clearance + safety):
            raise InvalidInputError(
                f"margin must exceed clearance + safety = {clearance + safety}, got {margin!r}"
            )
        entries = check_obstacles(obstacles)
        spec = robot.spec
        primitives = [e for e in entries if not isinstance(e, str)]
        added = add_obstacles(spec, primitives)
        spec.worldbody.add_geom(  # a point that collides with nothing, for containing()
            name=_PROBE,
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[1e-9, 0.0, 0.0],
            contype=0,
            conaffinity=0,
        )
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.clearance = float(clearance)
        self.safety = float(safety)
        self.gain = float(gain)
        self.margin = float(margin)
        self.joint_names = tuple(robot.names)
        self._qpos = np.array(
            [self.model.jnt_qposadr[self.model.joint(n).id] for n in robot.names], dtype=np.intp
        )
        self._dof = np.array(
            [self.model.jnt_dofadr[self.model.joint(n).id] for n in robot.names], dtype=np.intp
        )
        moving = _robot_bodies(
            self.model, self.model.jnt_bodyid[[self.model.joint(n).id for n in robot.names]]
        )
        collides = (self.model.geom_contype | self.model.geom_conaffinity) != 0
        robot_ids = [g for g in range(self.model.ngeom) if moving[self.model.geom_bodyid[g]]]
        self.robot_geoms = tuple(self.model.geom(g).name for g in robot_ids if collides[g])
        robot_ids = [g for g in robot_ids if collides[g]]
        scene = [g for g in range(self.model.ngeom) if not moving[self.model.geom_bodyid[g]]]
        scene_names = [self.model.geom(g).name for g in scene if collides[g]]
        names: list[str] = []
        for entry in entries:
            if entry == SCENE:
                names += [s for s in scene_names if s and s not in added]
            elif isinstance(entry, str):
                if entry not in scene_names:
                    raise UnknownChoiceError(
                        "static geom", entry, [*(s for s in scene_names if s), SCENE]
                    )
                names.append(entry)
        names += added
        self.obstacle_names = tuple(dict.fromkeys(names))
        obstacle_ids = [self.model.geom(n).id for n in self.obstacle_names]
        self._obstacle_pairs = np.array(
            [(a, b) for a in robot_ids for b in obstacle_ids if not self._joined(a, b)],
            dtype=np.intp,
        ).reshape(-1, 2)
        self._self_pairs = (
            self._non_adjacent(robot_ids, robot) if self_collision else np.zeros((0, 2), np.intp)
        )
        self._pairs = np.vstack([self._obstacle_pairs, self._self_pairs])
        self._rbound = self.model.geom_rbound[self._pairs].sum(axis=1)
        self._bounded = (self.model.geom_rbound[self._pairs] > 0.0).all(axis=1)
        self._fromto = np.empty(6)
        self._jac_a = np.empty((3, self.model.nv))
        self._jac_b = np.empty((3, self.model.nv))

    def _joined(self, robot_geom: int, scene_geom: int) -> bool:
        """True if a scene geom belongs to the robot's own fixed base: its body (not the world)
        is the parent of the robot geom's body, or the model excludes the two bodies' pair."""
        m = self.model
        a, b = int(m.geom_bodyid[robot_geom]), int(m.geom_bodyid[scene_geom])
        if b == 0:
            return False
        return m.body_parentid[a] == b or _excluded(m, a, b)

    def _non_adjacent(self, robot_ids: list[int], robot: Robot) -> NDArray[np.intp]:
        """Robot geom pairs on unrelated bodies that may collide.

        A model that lists body pairs to leave out (``<contact><exclude>``) says which pairs
        those are: every other pair of unrelated bodies is watched. A model without such a list
        gets every pair that does not touch at the home configuration."""
        m = self.model
        self._set(robot.q_home)
        excluded = m.nexclude > 0
        pairs = []
        for i, a in enumerate(robot_ids):
            for b in robot_ids[i + 1 :]:
                ba, bb = m.geom_bodyid[a], m.geom_bodyid[b]
                if ba == bb or m.body_parentid[ba] == bb or m.body_parentid[bb] == ba:
                    continue
                if excluded:
                    if not _excluded(m, int(ba), int(bb)):
                        pairs.append((a, b))
                elif mujoco.mj_geomDistance(m, self.data, a, b, _FAR, None) > self.clearance:
                    pairs.append((a, b))
        return np.array(pairs, dtype=np.intp).reshape(-1, 2)

    @property
    def obstacle_pairs(self) -> NDArray[np.intp]:
        """The robot-obstacle geom pairs watched, (m, 2) geom ids of :attr:`model`."""
        return self._obstacle_pairs.copy()

    @property
    def self_pairs(self) -> NDArray[np.intp]:
        """The robot-robot geom pairs watched (non-adjacent links), (m, 2) geom ids."""
        return self._self_pairs.copy()

    @property
    def pairs(self) -> int:
        """The number of geom pairs watched (robot-obstacle and self-collision)."""
        return len(self._pairs)

    def _set(self, q: NDArray) -> None:
        self.data.qpos[self._qpos] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    def __call__(self, q: NDArray) -> tuple[NDArray, NDArray] | None:
        """The rows ``G dq <= h`` at ``q`` for every pair within ``margin``, or None if none."""
        m, d = self.model, self.data
        self._set(q)
        centres = d.geom_xpos[self._pairs]
        gap = np.linalg.norm(centres[:, 0] - centres[:, 1], axis=1) - self._rbound
        near = np.flatnonzero(~self._bounded | (gap < self.margin))
        G, h = [], []
        fromto, jac_a, jac_b = self._fromto, self._jac_a, self._jac_b
        for k in near:
            a, b = self._pairs[k]
            dist = mujoco.mj_geomDistance(m, d, a, b, self.margin, fromto)
            if dist >= self.margin:
                continue
            n = fromto[3:] - fromto[:3]
            norm = float(np.linalg.norm(n))
            if norm < 1e-12:  # touching: fall back to the line between the geoms' centres
                n = d.geom_xpos[b] - d.geom_xpos[a]
                norm = float(np.linalg.norm(n))
            n = n / max(norm, 1e-12)
            if dist < 0.0:  # the witness segment points back into the robot geom
                n = -n
            mujoco.mj_jac(m, d, jac_a, None, fromto[:3], m.geom_bodyid[a])
            mujoco.mj_jac(m, d, jac_b, None, fromto[3:], m.geom_bodyid[b])
            G.append(n @ (jac_a[:, self._dof] - jac_b[:, self._dof]))
            # Overlapping pairs may not sink deeper (dq = 0 stays feasible); others keep clear.
            keep = self.clearance + self.safety
            h.append(self.gain * (dist - keep) if dist >= 0.0 else 0.0)
        if not G:
            return None
        return np.array(G), np.array(h)

    def distances(self, q: NDArray) -> list[GeomDistance]:
        """Every robot-obstacle distance at ``q`` (``mj_geomDistance``, no margin)."""
        self._set(q)
        m, d = self.model, self.data
        return [
            GeomDistance(
                float(mujoco.mj_geomDistance(m, d, a, b, _FAR, None)),
                m.geom(a).name,
                m.geom(b).name,
            )
            for a, b in self._obstacle_pairs
        ]

    def containing(self, point: ArrayLike) -> GeomDistance | None:
        """The obstacle closest to ``point`` (world frame) if the point is within the clearance of
        it (negative distance: inside it), else None. ``robot_geom`` names the point."""
        m, d = self.model, self.data
        probe = m.geom(_PROBE).id
        d.geom_xpos[probe] = np.asarray(point, dtype=float)  # static geoms are not moved
        d.geom_xmat[probe] = np.eye(3).ravel()  # by mj_kinematics: set the probe's pose itself
        near = [
            GeomDistance(float(mujoco.mj_geomDistance(m, d, probe, b, _FAR, None)), "point", name)
            for name, b in ((n, m.geom(n).id) for n in self.obstacle_names)
        ]
        closest = min(near, default=None)
        if closest is None or closest.distance >= self.clearance:
            return None
        return closest

    def path_clearance(self, rows: ArrayLike) -> PathClearance | None:
        """The robot-obstacle clearance of every row of a path, or None without obstacles."""
        if len(self._obstacle_pairs) == 0:
            return None
        closest = tuple(min(self.distances(q)) for q in np.asarray(rows, dtype=float))
        return PathClearance(np.array([c.distance for c in closest]), closest)


def _excluded(model: mujoco.MjModel, body_a: int, body_b: int) -> bool:
    """True if the model excludes the pair of bodies (``<contact><exclude>``)."""
    lo, hi = min(body_a, body_b), max(body_a, body_b)
    return bool(np.any(model.exclude_signature == (lo << 16) + hi))


def _robot_bodies(model: mujoco.MjModel, joint_bodies: ArrayLike) -> NDArray[np.bool_]:
    """Per body, whether a robot joint moves it (it is in the subtree of a robot joint's body)."""
    moving = np.zeros(model.nbody, dtype=bool)
    moving[np.asarray(joint_bodies)] = True
    for body in range(1, model.nbody):  # parents precede children in MuJoCo's body order
        moving[body] |= moving[model.body_parentid[body]]
    return moving


def blocked_message(path: PathClearance, clearance: float, reached: bool) -> str | None:
    """Why obstacles block a path, or None if they do not.

    A path is blocked if a row comes closer to an obstacle than ``clearance`` (less
    :data:`CLEARANCE_TOLERANCE`), or if it stops short of the goal within
    :data:`BLOCKING_DISTANCE` of the clearance at its last row.
    """
    colliding = np.flatnonzero(path.per_row < clearance - CLEARANCE_TOLERANCE)
    if colliding.size:
        row = int(colliding[0])
        c, worst = path.closest[row], path.minimum
        return (
            f"obstacle {c.obstacle!r} blocks the path: from row {row} robot geom "
            f"{c.robot_geom!r} is within the clearance {clearance * 1e3:.1f} mm of it "
            f"({c.distance * 1e3:.1f} mm); the closest is {worst.distance * 1e3:.1f} mm "
            f"({worst.robot_geom!r} and {worst.obstacle!r}) at row {path.worst_row}"
        )
    last = path.closest[-1]
    if not reached and last.distance <= clearance + BLOCKING_DISTANCE:
        return (
            f"obstacle {last.obstacle!r} blocks the path at row {len(path.per_row) - 1}: robot "
            f"geom {last.robot_geom!r} is {last.distance * 1e3:.1f} mm from it "
            f"(clearance {clearance * 1e3:.1f} mm)"
        )
    return None
