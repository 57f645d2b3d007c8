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

MAX_SAFETY_MARGIN = 0.05
"""The largest safety margin a plan accepts (m), ``PlanOptions.safety_margin``."""

BLOCKING_DISTANCE = SAFETY_MARGIN + 3e-3
"""A path that stops short of the goal within ``clearance + BLOCKING_DISTANCE`` (m) of an
obstacle is blocked by it."""

WATCH_DISTANCE = 0.1
"""Pairs farther apart than this (m) give no row (unless the clearance asks for more)."""

BINDING_SLACK = 1e-3
"""A pair within this (m) of the distance the rows keep is named as binding where no wanted
displacement is known."""

_FAR = 1e3
_PROBE = "sclerp_qp_probe"


# --- distances and the QP rows --------------------------------------------------------------------


class GeomDistance(NamedTuple):
    """The signed distance between a robot geom and an obstacle geom (or another robot geom).

    Attributes:
        distance: Signed distance (m), negative when they overlap.
        robot_geom: Name of the robot geom.
        obstacle: Name of the obstacle geom, or of the other robot geom of a self pair.
        self_pair: True for two robot geoms (non-adjacent links), False for an obstacle.
    """

    distance: float
    robot_geom: str
    obstacle: str
    self_pair: bool = False

    @property
    def names(self) -> tuple[str, str]:
        """``(robot_geom, obstacle)``."""
        return self.robot_geom, self.obstacle

    def describe(self) -> str:
        """The pair in words, e.g. ``robot geom 'w0_geom' and obstacle 'ball'``."""
        if self.self_pair:
            return f"robot geoms {self.robot_geom!r} and {self.obstacle!r} (a self pair)"
        return f"robot geom {self.robot_geom!r} and obstacle {self.obstacle!r}"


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
        self._hand_offset = self._site_offset(robot, robot_ids)

    def _site_offset(self, robot: Robot, robot_ids: list[int]) -> float | None:
        """See :meth:`hand_offset`: measured at the home configuration (it does not depend on q)."""
        m = self.model
        site = m.site(robot.ee_site).id
        own = [g for g in robot_ids if m.geom_bodyid[g] == m.site_bodyid[site]]
        if not own:
            return None
        self._set(robot.q_home)
        probe = m.geom(_PROBE).id
        self.data.geom_xpos[probe] = self.data.site_xpos[site]
        self.data.geom_xmat[probe] = np.eye(3).ravel()
        gaps = [mujoco.mj_geomDistance(m, self.data, probe, g, _FAR, None) for g in own]
        return float(min(gaps))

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

    @property
    def keep(self) -> float:
        """The distance the rows keep (m): ``clearance + safety``."""
        return self.clearance + self.safety

    def __call__(self, q: NDArray, margin_scale: float = 1.0) -> tuple[NDArray, NDArray] | None:
        """The rows ``G dq <= h`` at ``q`` for every pair within ``margin``, or None if none.

        Args:
            q: The configuration.
            margin_scale: The share of :attr:`safety` the rows keep, in [0, 1]: 1 for a QP whose
                box is the full step; ``(|dq| / step)^2`` (:func:`margin_scale`) for a known
                displacement ``dq``, whose second-order error shrinks with its square.
        """
        rows = self._rows(q, margin_scale)
        if not rows:
            return None
        return np.array([r[2] for r in rows]), np.array([r[3] for r in rows])

    def _rows(
        self, q: NDArray, margin_scale: float = 1.0
    ) -> list[tuple[int, float, NDArray, float]]:
        """``(pair, distance, G row, h)`` of every pair within ``margin`` at ``q``."""
        m, d = self.model, self.data
        self._set(q)
        centres = d.geom_xpos[self._pairs]
        gap = np.linalg.norm(centres[:, 0] - centres[:, 1], axis=1) - self._rbound
        near = np.flatnonzero(~self._bounded | (gap < self.margin))
        out = []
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
            G = n @ (jac_a[:, self._dof] - jac_b[:, self._dof])
            # Overlapping pairs may not sink deeper (dq = 0 stays feasible); others keep clear.
            keep = self.clearance + self.safety * margin_scale
            h = self.gain * (dist - keep) if dist >= 0.0 else 0.0
            out.append((int(k), float(dist), G, float(h)))
        return out

    def binding(self, q: NDArray, direction: NDArray | None = None) -> GeomDistance | None:
        """The pair whose row binds at ``q``, or None.

        Candidates are the pairs (self pairs included) within :data:`BINDING_SLACK` of the
        distance the rows keep (or closer). With ``direction`` (a wanted joint displacement), the
        candidate it brings closest fastest (``n^T (J_a - J_b) direction`` per unit gradient)
        binds; otherwise, or when it brings none closer, the candidate with the least slack.
        """
        rows = [r for r in self._rows(q) if r[1] - self.keep <= BINDING_SLACK]
        if not rows:
            return None
        if direction is not None:
            rate = [
                float(G @ direction) / max(float(np.linalg.norm(G)), 1e-12) for _, _, G, _ in rows
            ]
            j = int(np.argmax(rate))
            if rate[j] > 0.0:
                return self._pair(rows[j][0], rows[j][1])
        k, dist = min(((k, dist) for k, dist, _, _ in rows), key=lambda r: r[1])
        return self._pair(k, dist)

    def _pair(self, k: int, distance: float) -> GeomDistance:
        a, b = self._pairs[k]
        return GeomDistance(
            distance,
            self.model.geom(a).name,
            self.model.geom(b).name,
            k >= len(self._obstacle_pairs),
        )

    def pair_distances(self, q: NDArray) -> list[GeomDistance]:
        """Every distance the rows watch at ``q``: robot-obstacle pairs, then self pairs."""
        return [self._pair(k, float(d)) for k, d in enumerate(self._distance_row(q))]

    def _distance_row(self, q: NDArray) -> NDArray:
        """(P,) the distance of every watched pair at ``q`` (``mj_geomDistance``, no margin)."""
        self._set(q)
        m, d = self.model, self.data
        return np.array([mujoco.mj_geomDistance(m, d, a, b, _FAR, None) for a, b in self._pairs])

    def sinking_row(self, rows: ArrayLike) -> tuple[int, GeomDistance] | None:
        """The first row of a path where a pair comes closer than its allowance, and that pair;
        None if no row does.

        A pair's allowance is ``clearance`` or its distance at ``rows[0]``, whichever is smaller,
        less :data:`CLEARANCE_TOLERANCE`: no row may come closer than the clearance to an
        obstacle (or two watched links to each other) unless the start already does, and then
        no deeper than the start.
        """
        rows = np.asarray(rows, dtype=float)
        if len(rows) < 2 or len(self._pairs) == 0:
            return None
        allowed = np.minimum(self._distance_row(rows[0]), self.clearance) - CLEARANCE_TOLERANCE
        for i in range(1, len(rows)):
            d = self._distance_row(rows[i])
            short = np.flatnonzero(d < allowed)
            if short.size:
                k = int(short[np.argmin(d[short] - allowed[short])])
                return i, self._pair(k, float(d[k]))
        return None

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
        closest = self.nearest_obstacle(point)
        if closest is None or closest.distance >= self.clearance:
            return None
        return closest

    def nearest_obstacle(self, point: ArrayLike) -> GeomDistance | None:
        """The obstacle closest to ``point`` (world frame), its signed distance (negative inside),
        or None without obstacles. ``robot_geom`` names the point."""
        m, d = self.model, self.data
        probe = m.geom(_PROBE).id
        d.geom_xpos[probe] = np.asarray(point, dtype=float)  # static geoms are not moved
        d.geom_xmat[probe] = np.eye(3).ravel()  # by mj_kinematics: set the probe's pose itself
        near = [
            GeomDistance(float(mujoco.mj_geomDistance(m, d, probe, b, _FAR, None)), "point", name)
            for name, b in ((n, m.geom(n).id) for n in self.obstacle_names)
        ]
        return min(near, default=None)

    def hand_offset(self) -> float | None:
        """The signed distance (m) from the end-effector site to the collision geoms of its own
        body (negative inside one: minus the depth, the radius of the ball about the site that the
        geom contains), or None if that body has none.

        A robot geom keeps the clearance only if the site stays ``clearance - offset`` from every
        obstacle (the geom is rigid with the site, and a distance changes by at most the distance
        moved), so a screw whose poses take the site nearer forces the hand off them (see
        :mod:`sclerp_qp.planning.deviation_report`).
        """
        return self._hand_offset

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


def blocked_message(
    path: PathClearance,
    clearance: float,
    safety: float,
    reached: bool,
    binding: GeomDistance | None = None,
) -> str | None:
    """Why clearance pairs (obstacles, or the robot's own links) block a path, or None.

    A path is blocked if a row comes closer to an obstacle than ``clearance`` (less
    :data:`CLEARANCE_TOLERANCE`), or if it stops short of the goal where a pair binds
    (``binding``, found by the caller at the last row; self pairs included), or, without one,
    within :data:`BLOCKING_DISTANCE` of the clearance at its last row. (Self pairs that come
    closer than allowed are :meth:`ObstacleAvoidance.sinking_row`'s.)
    """
    colliding = np.flatnonzero(path.per_row < clearance - CLEARANCE_TOLERANCE)
    if colliding.size:
        row = int(colliding[0])
        c, worst = path.closest[row], path.minimum
        start = " (the start itself)" if row == 0 else ""
        return (
            f"obstacle {c.obstacle!r} blocks the path: from row {row}{start} robot geom "
            f"{c.robot_geom!r} is within the clearance {clearance * 1e3:.1f} mm of it "
            f"({c.distance * 1e3:.1f} mm); the closest is {worst.distance * 1e3:.1f} mm "
            f"({worst.robot_geom!r} and {worst.obstacle!r}) at row {path.worst_row}"
        )
    if reached:
        return None
    last = path.closest[-1]
    if binding is None and last.distance > clearance + BLOCKING_DISTANCE:
        return None
    pair = last if binding is None else binding
    apart = "they are" if pair.self_pair else f"robot geom {pair.robot_geom!r} is"
    return (
        f"{_blocker(pair)} the path at row {len(path.per_row) - 1}: {apart} "
        f"{pair.distance * 1e3:.2f} mm {'apart' if pair.self_pair else 'from it'}, "
        f"{kept_distance(pair.distance, clearance, safety)}"
    )


def margin_scale(dq: NDArray, step: NDArray) -> float:
    """The share of the safety margin a displacement ``dq`` needs: ``min(1, max_i |dq_i| /
    step_i)^2``. The margin bounds the second-order error of a full step; the error of a
    displacement is quadratic in its size."""
    return min(1.0, float(np.max(np.abs(dq) / step))) ** 2


def sinking_sentence(row: int, pair: GeomDistance) -> str:
    """Where a path comes closer than :meth:`ObstacleAvoidance.sinking_row` allows."""
    return (
        f"at row {row} {pair.describe()} are {pair.distance * 1e3:.1f} mm apart, closer than the "
        "clearance, or than at the start, allows"
    )


def _blocker(pair: GeomDistance) -> str:
    if pair.self_pair:
        return f"robot geoms {pair.robot_geom!r} and {pair.obstacle!r} (a self pair) block"
    return f"obstacle {pair.obstacle!r} blocks"


def kept_distance(distance: float, clearance: float, safety: float) -> str:
    """How ``distance`` stands against the distance the rows keep, the margin shown."""
    keep = clearance + safety
    if abs(distance - keep) <= 5e-5:
        where = "at"
    elif distance < keep:
        where = "within"
    else:
        where = f"{(distance - keep) * 1e3:.2f} mm beyond"
    return (
        f"{where} the distance the rows keep: clearance {clearance * 1e3:.1f} mm + safety "
        f"margin {safety * 1e3:.1f} mm = {keep * 1e3:.1f} mm (PlanOptions.safety_margin, 0 to "
        f"{MAX_SAFETY_MARGIN * 1e3:.0f} mm, the rows' allowance for their linearisation: a "
        "smaller one lets them come nearer, the path itself must keep the clearance)"
    )
