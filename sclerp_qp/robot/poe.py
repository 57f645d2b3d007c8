r"""The product-of-exponentials (PoE) description of a Robot's chain, with batched kinematics.

Lynch & Park's space-frame PoE formula (Modern Robotics, 4.1):

.. math::

    T_{world,ee}(q) = e^{[S_1] q_1} \cdots e^{[S_n] q_n} M,

where ``M = T_world_ee(0)`` is the home pose and ``S_i = (v_i, ω_i)`` the screw axis of joint
``i`` in the world frame at the reference configuration ``q = 0``, in the ``[v; ω]`` order of
the package: a revolute joint through the point ``p_i`` about the unit axis ``ω_i`` has
``S_i = (-ω_i × p_i, ω_i)``, a prismatic joint along ``ω_i`` has ``S_i = (ω_i, 0)``. The
spatial Jacobian (Modern Robotics, 5.1.1) has the columns

.. math::

    J_{s,i}(q) = [\mathrm{Ad}_{e^{[S_1] q_1} \cdots e^{[S_{i-1}] q_{i-1}}}] S_i,

so ``V_s = J_s(q) dq`` is the spatial twist ``[v_s; ω_s]`` of :meth:`Robot.kinematics`.

:func:`poe_chain` extracts ``S_i`` and ``M`` from the Robot's MuJoCo model: every robot joint
at 0, every other joint (a scene's door hinge, a frozen joint of the chain) at ``qpos0``, read
from ``data.xanchor``, ``data.xaxis`` and the site pose after ``mj_kinematics``. MuJoCo's joint
``ref`` needs no care: the reference configuration is wherever ``q = 0`` puts the chain. The
result is checked against MuJoCo on a few random configurations; a chain it does not match (to
:data:`CHECK_TOLERANCE`) gives None, and callers keep the sequential MuJoCo path.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from numpy.typing import NDArray

from ..geometry.so3 import cross, hat

if TYPE_CHECKING:
    from .kinematic import Kinematic
    from .robot import Robot

CHECK_TOLERANCE = 1e-9
"""Largest entry-wise difference from MuJoCo's pose and spatial Jacobian accepted (m, rad)."""

CHECKS = 4
"""Random configurations (inside the limits) the PoE is checked on when it is built."""

_CACHE = "_poe_chain"
_NONE = object()


@dataclass(frozen=True)
class PoeChain:
    """A serial chain as screw axes in the world frame and a home pose.

    Attributes:
        n: Number of joints (the Robot's, in the Robot's joint order).
        screws: (n, 6) screw axes ``S_i = [v_i; ω_i]`` at q = 0, world frame, Robot order.
        home: The 4x4 home pose ``M = T_world_ee(0)``.
        revolute: (n,) True for a revolute joint, False for a prismatic one.
        order: The Robot's joint indices from the base to the tip (the product's order).
        points: (n, 3) a point ``p_i`` on each revolute axis at q = 0 (zeros for prismatic).
    """

    n: int
    screws: NDArray
    home: NDArray
    revolute: NDArray
    order: NDArray
    points: NDArray

    def __post_init__(self) -> None:
        """Precompute, in chain order, each joint's exponential as a linear map of
        ``[1, sin θ, cos θ, θ]`` (Rodrigues: ``R = I + sin θ [ω] + (1 - cos θ) [ω]²``,
        ``t = (I - R) p`` for a revolute joint; ``R = I``, ``t = θ v`` for a prismatic one)."""
        basis = np.zeros((self.n, 4, 12))
        axes = np.zeros((self.n, 3))
        for k, i in enumerate(self.order):
            if self.revolute[i]:
                w, p = self.screws[i, 3:], self.points[i]
                K = hat(w)
                K2 = K @ K
                basis[k, 0, :9] = (np.eye(3) + K2).ravel()
                basis[k, 1, :9] = K.ravel()
                basis[k, 2, :9] = -K2.ravel()
                basis[k, 0, 9:] = -K2 @ p
                basis[k, 1, 9:] = -K @ p
                basis[k, 2, 9:] = K2 @ p
                axes[k] = w
            else:
                basis[k, 0, :9] = np.eye(3).ravel()
                basis[k, 3, 9:] = self.screws[i, :3]
                axes[k] = self.screws[i, :3]
        object.__setattr__(self, "_basis_t", np.ascontiguousarray(basis.transpose(0, 2, 1)))
        object.__setattr__(self, "_axes", axes)
        object.__setattr__(self, "_points", self.points[self.order])
        object.__setattr__(self, "_rev", self.revolute[self.order][:, None, None])

    def kinematics(self, Q: NDArray) -> tuple[NDArray, NDArray]:
        """``(T_world_ee, J_s)`` of every configuration in ``Q``, vectorised.

        Args:
            Q: (B, n) joint vectors in the Robot's joint order.

        Returns:
            ``T`` (B, 4, 4), the end-effector poses, and ``J_s`` (B, 6, n), the spatial
            Jacobians (rows ``[v; ω]``, columns in the Robot's joint order).
        """
        B, n = np.shape(Q)[0], self.n
        R, t, axis, point = self.frames(Q)
        J = np.empty((B, 6, n))
        J[:, :3, self.order] = np.where(self._rev, cross(point, axis), axis).transpose(1, 2, 0)
        J[:, 3:, self.order] = np.where(self._rev, axis, 0.0).transpose(1, 2, 0)
        T = np.zeros((B, 4, 4))
        T[:, :3, :3] = np.einsum("ikb,kj->bij", R[n], self.home[:3, :3])
        T[:, :3, 3] = np.einsum("ijb,j->bi", R[n], self.home[:3, 3]) + t[n].T
        T[:, 3, 3] = 1.0
        return T, J

    def frames(self, Q: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """The chain's prefix products and moved joint axes, batch-last, in chain order.

        Args:
            Q: (B, n) joint vectors in the Robot's joint order.

        Returns:
            ``(R, t, axis, point)``: ``P_k = e^[S_1]θ_1 ... e^[S_k]θ_k = [R_k | t_k]`` for
            k = 0..n (``R`` (n+1, 3, 3, B), ``t`` (n+1, 3, B); ``P_0 = I``), and joint k's world
            axis ``ω'_k`` and point ``p'_k`` (n, B, 3) as the joints before it carry them (the
            chain's k-th joint is the Robot's ``order[k]``). A body that the chain's first k
            joints move, and no other robot joint, is at ``P_k T_body(0)``.
        """
        Q = np.asarray(Q, dtype=float)
        B, n = Q.shape[0], self.n
        # Batch-last layout (..., B) throughout, so that numpy's inner loops run over the batch,
        # and joints in chain order. Every joint's e^[S_i]θ_i at once:
        # [R_i | t_i] = basis_i^T [1, sin θ, cos θ, θ].
        theta = Q[:, self.order].T  # (n, B)
        coef = np.stack([np.ones_like(theta), np.sin(theta), np.cos(theta), theta], axis=1)
        local = self._basis_t @ coef  # (n, 12, B)
        R_i, t_i = local[:, :9].reshape(n, 3, 3, B), local[:, 9:]
        # Prefix products P_k = e^[S_1]θ_1 ... e^[S_k]θ_k, P_0 = I.
        R = np.empty((n + 1, 3, 3, B))
        t = np.empty((n + 1, 3, B))
        R[0] = np.eye(3)[:, :, None]
        t[0] = 0.0
        for k in range(n):
            t[k + 1] = np.einsum("ijb,jb->ib", R[k], t_i[k]) + t[k]
            R[k + 1] = np.einsum("ikb,kjb->ijb", R[k], R_i[k])
        # J_s,i = Ad_(P_(i-1)) S_i: revolute [-ω' × p'; ω'], prismatic [ω'; 0], with ω', p' the
        # axis and a point on it carried by the joints before i.
        axis = np.einsum("nijb,nj->nib", R[:n], self._axes)  # (n, 3, B)
        point = np.einsum("nijb,nj->nib", R[:n], self._points) + t[:n]
        return R, t, np.swapaxes(axis, 1, 2), np.swapaxes(point, 1, 2)  # (n, B, 3)

    def fk(self, Q: NDArray) -> NDArray:
        """The end-effector poses (B, 4, 4) of ``Q`` (B, n)."""
        return self.kinematics(Q)[0]


def poe_chain(robot: object) -> PoeChain | None:
    """The PoE description of a :class:`~sclerp_qp.Robot`, built once and cached on it.

    Args:
        robot: A Robot (anything without a MuJoCo ``model`` and the Robot's joint addresses
            gives None).

    Returns:
        The chain, or None when it does not reproduce MuJoCo's ``kinematics`` to
        :data:`CHECK_TOLERANCE` on :data:`CHECKS` random configurations (callers then keep the
        sequential path). The cache is a plain attribute: a pickled Robot rebuilds it.
    """
    cached = getattr(robot, "__dict__", {}).get(_CACHE)
    if cached is not None:
        return None if cached is _NONE else cached
    try:
        chain = _extract(robot)  # type: ignore[arg-type]
    except (AttributeError, TypeError, ValueError):
        chain = None
    if chain is not None and not _matches(robot, chain):  # type: ignore[arg-type]
        chain = None
    try:
        robot.__dict__[_CACHE] = _NONE if chain is None else chain
    except AttributeError:
        pass
    return chain


def batch_kinematics(robot: Kinematic, Q: NDArray) -> tuple[NDArray, NDArray]:
    """``(T_world_ee, J_s)`` of every row of ``Q`` (B, n): (B, 4, 4) and (B, 6, n).

    The chain's vectorised PoE where :func:`poe_chain` has one (equal to MuJoCo's to
    :data:`CHECK_TOLERANCE`), else ``robot.kinematics`` row by row.
    """
    Q = np.asarray(Q, dtype=float).reshape(-1, robot.n)
    chain = poe_chain(robot)
    if chain is not None:
        return chain.kinematics(Q)
    T = np.empty((len(Q), 4, 4))
    J = np.empty((len(Q), 6, robot.n))
    for k, q in enumerate(Q):
        T[k], J[k] = robot.kinematics(q)
    return T, J


def _extract(robot: Robot) -> PoeChain | None:
    """Screw axes and home pose read from the model at q = 0 (other joints at qpos0)."""
    model = robot.model
    n = int(robot.n)
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in robot.names]
    if min(ids) < 0:
        return None
    hinge, slide = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)
    kinds = [int(model.jnt_type[j]) for j in ids]
    if any(k not in (hinge, slide) for k in kinds):
        return None
    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    data.qpos[np.asarray(robot.qpos_adr)] = 0.0
    mujoco.mj_kinematics(model, data)
    screws = np.zeros((n, 6))
    points = np.zeros((n, 3))
    for i, j in enumerate(ids):
        w = np.array(data.xaxis[j], dtype=float)
        w /= np.linalg.norm(w)
        if kinds[i] == hinge:
            p = np.array(data.xanchor[j], dtype=float)
            screws[i] = np.concatenate([-np.cross(w, p), w])
            points[i] = p
        else:
            screws[i, :3] = w
    home = np.eye(4)
    home[:3, :3] = data.site_xmat[robot.site_id].reshape(3, 3)
    home[:3, 3] = data.site_xpos[robot.site_id]
    # MuJoCo numbers joints depth first, so a chain's joints in id order run base to tip.
    order = np.argsort(ids, kind="stable")
    revolute = np.array([k == hinge for k in kinds])
    for a in (screws, home, revolute, order, points):
        a.setflags(write=False)
    return PoeChain(n, screws, home, revolute, order, points)


def _matches(robot: Robot, chain: PoeChain) -> bool:
    """True if the chain reproduces ``robot.kinematics`` on random configurations."""
    rng = np.random.default_rng(0)
    Q = rng.uniform(robot.lower, robot.upper, (CHECKS, chain.n))
    Q[0] = np.clip(0.0, robot.lower, robot.upper)
    T, J = chain.kinematics(Q)
    for k, q in enumerate(Q):
        T_mj, J_mj = robot.kinematics(q)
        if not (
            np.abs(T[k] - T_mj).max() <= CHECK_TOLERANCE
            and np.abs(J[k] - J_mj).max() <= CHECK_TOLERANCE
        ):
            return False
    return True
