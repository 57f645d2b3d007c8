"""The clearance of many configurations at once: the geom pairs of an ObstacleAvoidance, batched.

:class:`~sclerp_qp.ik.collision.ObstacleAvoidance` watches robot-obstacle pairs and
robot-robot pairs (non-adjacent links) and measures them one configuration at a time with
MuJoCo's ``mj_geomDistance``. A whole-path planner screens thousands of IK solutions, so this
class measures the same pairs for a batch of configurations in NumPy: the geom poses by the body
tree (:class:`~sclerp_qp.robot.bodies.BodyTree`), then the exact distance of each pair, a
segment-segment distance for spheres and capsules (a sphere is a segment of length 0) and a
segment-box distance for a capsule or sphere against a box, less the radii. These equal
``mj_geomDistance`` where the geoms are apart (to rounding; tested); where they overlap the
value is negative but not MuJoCo's penetration depth. Pairs of other geom types (meshes,
planes, cylinders, ellipsoids) are measured by ``mj_geomDistance``, one configuration at a time.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from ...geometry.segments import (
    closest_segment_box_points,
    closest_segment_points,
    point_box_distances,
)
from ...ik.collision import ObstacleAvoidance
from ...robot.bodies import BodyTree
from ...robot.poe import PoeChain

_SEGMENT_TYPES = (int(mujoco.mjtGeom.mjGEOM_SPHERE), int(mujoco.mjtGeom.mjGEOM_CAPSULE))
_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)
_FAR = 1e3


class Clearances(NamedTuple):
    """The smallest distance of each configuration, robot-obstacle and robot-robot.

    Attributes:
        obstacle: (B,) the smallest robot-obstacle distance (m; inf without obstacle pairs).
        obstacle_pair: (B,) the index of that pair in :attr:`BatchClearance.obstacle_names`.
        self: (B,) the smallest distance between non-adjacent links (m; inf without pairs).
        self_pair: (B,) the index of that pair in :attr:`BatchClearance.self_names`.
    """

    obstacle: NDArray
    obstacle_pair: NDArray
    self: NDArray
    self_pair: NDArray

    def clear(self, clearance: float, tolerance: float = 0.0) -> NDArray:
        """Per configuration: every pair at least ``clearance - tolerance`` apart."""
        limit = clearance - tolerance
        return (self.obstacle >= limit) & (self.self >= limit)


class BatchClearance:
    """The pairs of an :class:`~sclerp_qp.ik.collision.ObstacleAvoidance`, measured in batches.

    Attributes:
        avoidance: The ObstacleAvoidance whose model and pairs are measured.
        obstacle_names: ``(robot geom, obstacle)`` of each robot-obstacle pair.
        self_names: ``(geom, geom)`` of each robot-robot pair.
    """

    def __init__(self, avoidance: ObstacleAvoidance, chain: PoeChain | None = None) -> None:
        """Measure ``avoidance``'s pairs; with the robot's PoE ``chain`` the geom poses come
        from its prefix products (:class:`~sclerp_qp.robot.bodies.BodyTree`)."""
        self.avoidance = avoidance
        model = avoidance.model
        self._tree = BodyTree(model, avoidance.joint_names, chain)
        self._obstacle = avoidance.obstacle_pairs
        self._self = avoidance.self_pairs
        self.obstacle_names = tuple(
            (model.geom(a).name, model.geom(b).name) for a, b in self._obstacle
        )
        self.self_names = tuple((model.geom(a).name, model.geom(b).name) for a, b in self._self)
        pairs = np.vstack([self._obstacle, self._self])
        self._geoms = np.unique(pairs) if len(pairs) else np.zeros(0, dtype=np.intp)
        self._slot = {int(g): k for k, g in enumerate(self._geoms)}
        types = model.geom_type
        kind = np.array([_kind(int(types[a]), int(types[b])) for a, b in pairs], dtype=int)
        self._pairs = pairs
        self._segseg = np.flatnonzero(kind == 0)
        self._segbox = np.flatnonzero(kind == 1)  # the box is the pair's second geom
        self._other = np.flatnonzero(kind == 2)
        self._data = mujoco.MjData(model)

    def distances(self, Q: NDArray, exact_below: float = np.inf) -> NDArray:
        """(B, m) the signed distance of every pair (robot-obstacle first, then robot-robot) at
        each configuration of ``Q`` (B, n).

        Args:
            Q: (B, n) configurations.
            exact_below: Distances below this (m) are exact; a capsule-box pair whose cheap
                lower bound (the box's distance from the capsule's centre, less its half length
                and radius) is at least this gets that bound instead.
        """
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        return self._measure(Q, self._tree.kinematics(Q), exact_below, False)[0]

    def field(self, Q: NDArray, active: float) -> tuple[NDArray, NDArray]:
        """``(d, grad)``: each pair's signed distance (B, m) and, for pairs closer than
        ``active`` (m), its gradient ``∂d/∂q`` (B, m, n) (zero rows for the others).

        The gradient of a distance is ``n^T (J_b(x_b) - J_a(x_a))``, ``x_a``, ``x_b`` the closest
        points of the pair's segments (or segment and box), ``n`` the unit vector from ``x_a`` to
        ``x_b`` and ``J`` the points' translational Jacobians (zero on a static geom).
        Overlapping pairs take ``n`` along the line between their centres.
        """
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        kin = self._tree.kinematics(Q)
        d, x_a, x_b = self._measure(Q, kin, active, True)
        B, m = d.shape
        grad = np.zeros((B, m, Q.shape[1]))
        near = d < active
        if not near.any():
            return d, grad
        rows, pairs = np.nonzero(near)
        n = x_b[rows, pairs] - x_a[rows, pairs]
        n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)
        body = self.avoidance.model.geom_bodyid[self._pairs[pairs]]  # (k, 2)
        axes, anchors = kin[2][rows], kin[3][rows]
        J_a = self._tree.point_jacobians(x_a[rows, pairs][:, None], body[:, :1], axes, anchors)
        J_b = self._tree.point_jacobians(x_b[rows, pairs][:, None], body[:, 1:], axes, anchors)
        grad[rows, pairs] = np.einsum("ki,kij->kj", n, (J_b - J_a)[:, 0])
        return d, grad

    def _measure(
        self, Q: NDArray, kin: tuple, exact_below: float, witnesses: bool
    ) -> tuple[NDArray, NDArray | None, NDArray | None]:
        """Distances (B, m) and, with ``witnesses``, the closest points (B, m, 3) of each pair
        (``x_a`` on the first geom's segment, ``x_b`` on the second's segment or box); for an
        overlapping pair ``x_b`` is the second geom's centre."""
        B, m = Q.shape[0], self.avoidance.model
        out = np.empty((B, len(self._pairs)))
        x_a = np.zeros((B, len(self._pairs), 3)) if witnesses else None
        x_b = np.zeros((B, len(self._pairs), 3)) if witnesses else None
        if len(self._pairs) == 0:
            return out, x_a, x_b
        poses = self._tree.geom_poses_of(kin, self._geoms)
        slot = np.vectorize(self._slot.__getitem__, otypes=[np.intp])
        if self._segseg.size:
            a, b = self._pairs[self._segseg].T
            (a0, a1), (b0, b1) = _segments(m, poses, slot(a), a), _segments(m, poses, slot(b), b)
            gap, s, t = closest_segment_points(a0, a1, b0, b1)
            out[:, self._segseg] = gap - m.geom_size[a, 0] - m.geom_size[b, 0]
            if witnesses:
                x_a[:, self._segseg] = a0 + s[..., None] * (a1 - a0)
                x_b[:, self._segseg] = b0 + t[..., None] * (b1 - b0)
        if self._segbox.size:
            a, b = self._pairs[self._segbox].T
            p0, p1 = _segments(m, poses, slot(a), a)
            R, c = poses.R[:, slot(b)], poses.p[:, slot(b)]
            # the segment in the box frame: x_box = R^T (x - c)
            e0 = np.einsum("bkji,bkj->bki", R, p0 - c)
            e1 = np.einsum("bkji,bkj->bki", R, p1 - c)
            half = np.broadcast_to(m.geom_size[b], e0.shape)
            reach = 0.5 * np.linalg.norm(e1 - e0, axis=-1)
            gap = point_box_distances(0.5 * (e0 + e1), half) - reach  # a lower bound
            near = gap - m.geom_size[a, 0] < exact_below
            gap[near], s_near = closest_segment_box_points(e0[near], e1[near], half[near])
            out[:, self._segbox] = gap - m.geom_size[a, 0]
            if witnesses:
                s = np.full(gap.shape, 0.5)
                s[near] = s_near
                x = e0 + s[..., None] * (e1 - e0)
                inside = gap <= 0.0
                y = np.where(inside[..., None], 0.0, np.clip(x, -half, half))
                x_a[:, self._segbox] = c + np.einsum("bkij,bkj->bki", R, x)
                x_b[:, self._segbox] = c + np.einsum("bkij,bkj->bki", R, y)
        if self._other.size:
            fromto = np.empty(6)
            for i, q in enumerate(Q):
                self._data.qpos[self._tree.qpos_adr] = q
                mujoco.mj_kinematics(m, self._data)
                for k in self._other:
                    a, b = self._pairs[k]
                    out[i, k] = mujoco.mj_geomDistance(m, self._data, a, b, _FAR, fromto)
                    if witnesses:
                        x_a[i, k], x_b[i, k] = fromto[:3], fromto[3:]
                        if out[i, k] < 0.0:  # MuJoCo's witness segment points back inside
                            x_b[i, k] = self._data.geom_xpos[b]
        return out, x_a, x_b

    def clearances(self, Q: NDArray, exact_below: float = np.inf) -> Clearances:
        """The smallest robot-obstacle and robot-robot distance of each configuration (exact
        below ``exact_below``, see :meth:`distances`)."""
        d = self.distances(Q, exact_below)
        n_obs = len(self._obstacle)
        obs, own = d[:, :n_obs], d[:, n_obs:]
        B = d.shape[0]
        inf, none = np.full(B, np.inf), np.zeros(B, dtype=np.intp)
        return Clearances(
            obs.min(axis=1) if n_obs else inf,
            obs.argmin(axis=1) if n_obs else none,
            own.min(axis=1) if own.shape[1] else inf,
            own.argmin(axis=1) if own.shape[1] else none,
        )


def _kind(type_a: int, type_b: int) -> int:
    """0: sphere/capsule pair; 1: sphere/capsule against a box (second); 2: anything else."""
    if type_a in _SEGMENT_TYPES and type_b in _SEGMENT_TYPES:
        return 0
    if type_a in _SEGMENT_TYPES and type_b == _BOX:
        return 1
    return 2


def _segments(
    model: mujoco.MjModel, poses, slots: NDArray, geoms: NDArray
) -> tuple[NDArray, NDArray]:
    """The ends (B, k, 3) of the sphere/capsule geoms ``geoms``: the centre ± half length along
    the geom's z axis (0 for a sphere)."""
    half = np.where(
        model.geom_type[geoms] == int(mujoco.mjtGeom.mjGEOM_CAPSULE), model.geom_size[geoms, 1], 0.0
    )
    axis = poses.R[:, slots][..., 2] * half[None, :, None]
    centre = poses.p[:, slots]
    return centre - axis, centre + axis
