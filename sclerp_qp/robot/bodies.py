r"""Batched forward kinematics of every body and geom of a MuJoCo model: many configurations at
once, for clearance checks of many candidate configurations.

MuJoCo's body tree: body ``b`` sits at ``T_parent(b) · [R(quat_b) | pos_b]`` (its ``body_pos``,
``body_quat``), then each of its joints moves it: a hinge about the unit axis ``a`` through the
anchor ``c`` (both in the body frame) by ``θ`` is ``[R_a(θ) | c - R_a(θ) c]`` (Rodrigues), a
slide along ``a`` is ``[I | θ a]``. A geom sits at ``T_body · [R(geom_quat) | geom_pos]``. The
robot's joints take their values from each configuration, every other joint (a scene's door
hinge) stays at ``qpos0``, as in :meth:`~sclerp_qp.Robot.kinematics`. Checked against MuJoCo's
``mj_kinematics`` in the tests.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from ..geometry.so3 import cross
from .poe import PoeChain, poe_chain
from .robot import Robot


class GeomPoses(NamedTuple):
    """World poses of some geoms for a batch of configurations.

    Attributes:
        R: (B, G, 3, 3) rotations ``R_world_geom``.
        p: (B, G, 3) positions (m).
    """

    R: NDArray
    p: NDArray


class BodyTree:
    """The body tree of a model, to compute body and geom poses of many configurations at once.

    Attributes:
        model: The MuJoCo model (a robot's, or a planning model with obstacles added).
        qpos_adr: The ``qpos`` index of each robot joint, in the robot's joint order.
    """

    def __init__(
        self, model: mujoco.MjModel, joint_names: tuple[str, ...], chain: PoeChain | None = None
    ) -> None:
        """Read the tree of ``model``; ``joint_names`` are the robot's joints, in its order.

        With the robot's PoE ``chain`` (:func:`~sclerp_qp.robot.poe.poe_chain`), and where every
        body is moved by a leading part of the chain (a serial arm), a body's pose is the
        chain's prefix product times its pose at q = 0: ``T_b(q) = P_k(q) T_b(0)``, all bodies
        at once; otherwise body by body down the tree.

        Raises:
            ValueError: A robot joint that is not a hinge or slide, or not in the model.
        """
        self.model = model
        ids = [model.joint(name).id for name in joint_names]
        self.qpos_adr = np.array([model.jnt_qposadr[j] for j in ids], dtype=np.intp)
        column = {j: k for k, j in enumerate(ids)}
        hinge, slide = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)
        self._joints: list[list[tuple[int, bool, NDArray, NDArray, float]]] = []
        for b in range(model.nbody):
            moves = []
            for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
                kind = int(model.jnt_type[j])
                if kind not in (hinge, slide):
                    if j in column:
                        raise ValueError(f"robot joint {model.joint(j).name!r} is not 1-dof")
                    continue  # a free or ball joint of the scene: left at qpos0 below
                axis = np.array(model.jnt_axis[j], dtype=float)
                axis /= np.linalg.norm(axis)
                fixed = float(model.qpos0[model.jnt_qposadr[j]])
                moves.append(
                    (column.get(j, -1), kind == hinge, axis, np.array(model.jnt_pos[j]), fixed)
                )
            self._joints.append(moves)
        self._static = self._static_poses()
        self.moves = np.zeros((model.nbody, len(ids)), dtype=bool)
        """(nbody, n): whether robot joint j moves body b (b is its body or a descendant)."""
        for b in range(1, model.nbody):
            self.moves[b] = self.moves[model.body_parentid[b]]
            for col, *_ in self._joints[b]:
                if col >= 0:
                    self.moves[b, col] = True
        self.revolute = np.array([int(model.jnt_type[j]) == hinge for j in ids], dtype=bool)
        """(n,): revolute (hinge) robot joints; the others slide."""
        self._chain = chain if chain is not None and self._serial(chain) else None
        if self._chain is not None:
            data = mujoco.MjData(model)
            data.qpos[:] = model.qpos0
            data.qpos[self.qpos_adr] = 0.0
            mujoco.mj_kinematics(model, data)
            self._home_R = data.xmat.reshape(-1, 3, 3).copy()
            self._home_p = data.xpos.copy()
            self._prefix = self.moves.sum(axis=1)  # the chain prefix that moves each body

    def _serial(self, chain: PoeChain) -> bool:
        """True if the joints moving each body are the chain's first k, for some k."""
        if chain.n != self.moves.shape[1]:
            return False
        for moved in self.moves:
            k = int(moved.sum())
            if not moved[np.asarray(chain.order[:k])].all():
                return False
        return True

    def _static_poses(self) -> tuple[NDArray, NDArray]:
        """Every body's pose at ``qpos0`` (bodies no robot joint moves keep it)."""
        data = mujoco.MjData(self.model)
        data.qpos[:] = self.model.qpos0
        mujoco.mj_kinematics(self.model, data)
        return data.xmat.reshape(-1, 3, 3).copy(), data.xpos.copy()

    def body_poses(self, Q: NDArray) -> tuple[NDArray, NDArray]:
        """``(R, p)``: (B, nbody, 3, 3) and (B, nbody, 3), every body's world pose at each row of
        ``Q`` (B, n)."""
        return self.kinematics(Q)[:2]

    def kinematics(self, Q: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """``(R, p, axes, anchors)``: every body's world pose (as :meth:`body_poses`) and each
        robot joint's world axis and a point on it, (B, n, 3) each (for a slide joint the point
        is its body's origin), at each row of ``Q`` (B, n)."""
        Q = np.asarray(Q, dtype=float)
        if self._chain is not None:
            return self._chain_kinematics(Q)
        B, m = Q.shape[0], self.model
        R = np.empty((B, m.nbody, 3, 3))
        p = np.empty((B, m.nbody, 3))
        axes = np.zeros((B, len(self.qpos_adr), 3))
        anchors = np.zeros((B, len(self.qpos_adr), 3))
        R[:, 0], p[:, 0] = np.eye(3), 0.0
        for b in range(1, m.nbody):
            parent = m.body_parentid[b]
            if not self._joints[b] and self._fixed(b):
                R[:, b], p[:, b] = self._static[0][b], self._static[1][b]
                continue
            R_local = _quat_matrix(m.body_quat[b])
            Rb = R[:, parent] @ R_local
            pb = p[:, parent] + R[:, parent] @ m.body_pos[b]
            for col, revolute, axis, anchor, fixed in self._joints[b]:
                if col >= 0:
                    axes[:, col] = Rb @ axis
                    anchors[:, col] = pb + Rb @ anchor
                theta = Q[:, col] if col >= 0 else np.full(B, fixed)
                if revolute:
                    Rj = _axis_angle(axis, theta)
                    tj = anchor - Rj @ anchor
                else:
                    Rj = np.broadcast_to(np.eye(3), (B, 3, 3))
                    tj = theta[:, None] * axis
                pb = pb + np.einsum("bij,bj->bi", Rb, tj)
                Rb = Rb @ Rj
            R[:, b], p[:, b] = Rb, pb
        return R, p, axes, anchors

    def _chain_kinematics(self, Q: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """:meth:`kinematics` from the chain's prefix products, ``T_b = P_k T_b(0)``."""
        chain = self._chain
        R_k, t_k, axis, point = chain.frames(Q)  # batch-last, chain order
        R_k = np.moveaxis(R_k, -1, 0)[:, self._prefix]  # (B, nbody, 3, 3)
        t_k = np.moveaxis(t_k, -1, 0)[:, self._prefix]  # (B, nbody, 3)
        R = R_k @ self._home_R
        p = np.einsum("bkij,kj->bki", R_k, self._home_p) + t_k
        axes = np.empty((Q.shape[0], chain.n, 3))
        anchors = np.empty_like(axes)
        axes[:, chain.order] = np.swapaxes(axis, 0, 1)
        anchors[:, chain.order] = np.swapaxes(point, 0, 1)
        return R, p, axes, anchors

    def geom_poses(self, Q: NDArray, geoms: NDArray) -> GeomPoses:
        """The world poses of the geoms ``geoms`` (ids) at each row of ``Q``."""
        return self.geom_poses_of(self.body_poses(Q), geoms)

    def geom_poses_of(self, bodies: tuple[NDArray, NDArray], geoms: NDArray) -> GeomPoses:
        """The world poses of the geoms ``geoms`` (ids) from body poses ``(R, p)``."""
        m = self.model
        R_body, p_body = bodies[:2]
        body = m.geom_bodyid[geoms]
        R_local = np.array([_quat_matrix(m.geom_quat[g]) for g in geoms]).reshape(-1, 3, 3)
        Rb, pb = R_body[:, body], p_body[:, body]
        return GeomPoses(Rb @ R_local, pb + np.einsum("bgij,gj->bgi", Rb, m.geom_pos[geoms]))

    def point_jacobians(
        self, points: NDArray, bodies: NDArray, axes: NDArray, anchors: NDArray
    ) -> NDArray:
        """(B, k, 3, n) translational Jacobians (world axes) of points fixed to bodies.

        Column j of a point ``x`` on a body that joint j moves is ``ω_j × (x - c_j)`` for a
        hinge (axis ``ω_j`` through ``c_j``) and ``ω_j`` for a slide; 0 otherwise.

        Args:
            points: (B, k, 3) world points.
            bodies: (k,) or (B, k) the body each point is fixed to.
            axes, anchors: (B, n, 3) the joints' world axes and points (:meth:`kinematics`).
        """
        r = points[:, :, None, :] - anchors[:, None, :, :]  # (B, k, n, 3)
        w = np.broadcast_to(axes[:, None], r.shape)
        cols = np.where(self.revolute[None, None, :, None], cross(w, r), w)
        moved = self.moves[bodies]
        cols = cols * (moved if moved.ndim == 3 else moved[None])[..., None]
        return np.swapaxes(cols, -1, -2)

    def _fixed(self, body: int) -> bool:
        """True if no joint moves the body or any of its ancestors."""
        m = self.model
        while body > 0:
            if m.body_jntnum[body] > 0:
                return False
            body = m.body_parentid[body]
        return True

    @classmethod
    def of(cls, robot: Robot, model: mujoco.MjModel | None = None) -> BodyTree:
        """The tree of ``model`` (default ``robot.model``) with ``robot``'s joints, on its PoE
        chain where it has one."""
        return cls(robot.model if model is None else model, robot.names, poe_chain(robot))


def _quat_matrix(quat: NDArray) -> NDArray:
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat, dtype=float))
    return out.reshape(3, 3)


def _axis_angle(axis: NDArray, theta: NDArray) -> NDArray:
    """(B, 3, 3) rotations by ``theta`` (B,) about the unit ``axis`` (Rodrigues)."""
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    K2 = K @ K
    s, c = np.sin(theta)[:, None, None], np.cos(theta)[:, None, None]
    return np.eye(3) + s * K + (1.0 - c) * K2
