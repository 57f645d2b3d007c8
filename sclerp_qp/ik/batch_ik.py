r"""Batched inverse kinematics inside the joint limits: many (start, goal pose) problems at once.

Every problem iterates damped least squares (Levenberg-Marquardt) on the world-frame pose error

.. math::

    e = \begin{bmatrix} p_{goal} - p \\ \log(R_{goal} R^T)^\vee \end{bmatrix},
    \qquad
    J = \begin{bmatrix} J_v - [p] J_\omega \\ J_\omega \end{bmatrix},

where ``J`` is the end-effector point Jacobian (world axes) from the spatial Jacobian
``J_s = [J_v; J_ω]`` of :class:`~sclerp_qp.robot.poe.PoeChain` (see
:func:`~sclerp_qp.geometry.se3.point_jacobian`). Like :func:`~sclerp_qp.ik.multistart.pose_ik`
each iteration targets a pose at most 0.2 m and 0.5 rad from the current one toward the goal
(the error ``e_t`` with ``dp`` and ``ω`` clipped to those lengths) and moves a joint at most
0.5 rad (or m):

.. math::

    \min_{dq}\; |W (J dq - e_t)|^2 + \lambda |dq|^2 \quad \text{s.t.} \quad
    \max(lower - q, -0.5) \le dq \le \min(upper - q, 0.5),

with ``W = diag(1, 1, 1, 0.5, 0.5, 0.5)`` and ``λ = 1e-5``, the IK weights of ``pose_ik``. The
box is kept by an active set: a joint whose step leaves its box is fixed at the bound and the
others are solved again; a fixed joint whose gradient points back inside is released. The step
is finally clipped into the box, so every iterate is inside the limits.

Each problem keeps its best iterate (position + 0.1 m/rad orientation error) and stops when it
is within the tolerances, when ``patience`` iterations bring no 1% improvement, or at the
iteration budget. The returned errors are recomputed by MuJoCo (``robot.kinematics``), so
nothing reported rests on the PoE alone.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..geometry.se3 import ORIENTATION_WEIGHT
from ..geometry.so3 import cross, rotation_angle, rotation_vectors
from ..robot.kinematic import Kinematic
from ..robot.poe import PoeChain

MAX_TRANSLATION, MAX_ROTATION, MAX_JOINT_STEP = 0.2, 0.5, 0.5
"""The step limits of :func:`~sclerp_qp.ik.multistart.pose_ik` (m, rad, rad or m)."""

LSQ_ORIENTATION_WEIGHT = 0.5
"""``W``'s orientation entries (the position ones are 1): pose_ik's IK weights."""

DAMPING = 1e-5
"""``λ``, pose_ik's damping weight."""

_ACTIVE_SET_PASSES = 3


class BatchIkResult(NamedTuple):
    """The best iterate of every problem and its errors (recomputed by MuJoCo).

    Attributes:
        q: (B, n) configurations, inside the limits.
        position_error: (B,) ``|p(q) - p_goal|`` (m).
        orientation_error: (B,) the angle between ``R(q)`` and ``R_goal`` (rad).
    """

    q: NDArray
    position_error: NDArray
    orientation_error: NDArray

    @property
    def error(self) -> NDArray:
        """Position + 0.1 m/rad orientation error (m), per problem."""
        return self.position_error + ORIENTATION_WEIGHT * self.orientation_error

    def reaches(self, position_tolerance: float, orientation_tolerance: float) -> NDArray:
        """Per problem, True if both errors are within the tolerances."""
        return (self.position_error <= position_tolerance) & (
            self.orientation_error <= orientation_tolerance
        )


def batch_ik(
    robot: Kinematic,
    chain: PoeChain,
    T_goals: NDArray,
    starts: NDArray,
    position_tolerance: float = 1e-5,
    orientation_tolerance: float = 1e-4,
    max_iterations: int = 100,
    patience: int = 10,
    groups: NDArray | None = None,
    closest: bool | NDArray = False,
    recheck: bool = True,
) -> BatchIkResult:
    """Solve ``T_world_ee(q_b) = T_goals[b]`` from ``starts[b]`` inside the limits, for every b.

    Args:
        robot: The robot (limits; MuJoCo's ``kinematics`` rechecks the results).
        chain: Its PoE description (:func:`~sclerp_qp.robot.poe.poe_chain`).
        T_goals: (B, 4, 4) goal poses ``T_world_ee``.
        starts: (B, n) starting configurations (clipped into the limits).
        position_tolerance: A problem stops below this position error (m).
        orientation_tolerance: And this orientation error (rad).
        max_iterations: The iteration budget of each problem.
        patience: A problem stops after this many iterations without a 1% improvement.
        groups: (B,) integer labels: once one problem of a group is within the tolerances the
            others of its group stop too (multi-start: one solution per goal is enough). None:
            every problem runs on its own.
        closest: Minimise the reported distance ``|dp| + 0.1 |ω|`` rather than the least-squares
            error (one bool, or one per problem): ``W`` is reweighted every iteration to
            ``diag(1/|dp|, 0.1/|ω|)`` (iteratively reweighted least squares, whose fixed points
            are the distance's stationary points in the box). For goals outside the reach, to
            find the closest pose.
        recheck: Recompute the returned errors by ``robot.kinematics`` (one MuJoCo call a
            problem); False: by the chain, in one batch (equal to MuJoCo's to
            :data:`~sclerp_qp.robot.poe.CHECK_TOLERANCE`), for callers that only rank starts.

    Returns:
        The best iterate of each problem, with errors recomputed by ``robot.kinematics`` (or
        the chain, without ``recheck``).
    """
    lower, upper = np.asarray(robot.lower, float), np.asarray(robot.upper, float)
    Q = np.clip(np.array(starts, dtype=float), lower, upper)
    B = Q.shape[0]
    T_goals = np.asarray(T_goals, dtype=float)
    p_goal, R_goal = T_goals[:, :3, 3], T_goals[:, :3, :3]
    label = np.arange(B) if groups is None else np.asarray(groups, dtype=np.intp)
    solved = np.zeros(int(label.max()) + 1 if B else 0, dtype=bool)  # per group
    best_q = Q.copy()
    best = np.full(B, np.inf)
    stalled = np.zeros(B, dtype=int)
    active = np.arange(B)
    w2 = np.array([1.0, 1.0, 1.0] + [LSQ_ORIENTATION_WEIGHT**2] * 3)
    irls = np.broadcast_to(np.asarray(closest, dtype=bool), (B,)) if np.any(closest) else None
    for _ in range(max_iterations):
        q = Q[active]
        T, J_s = chain.kinematics(q)
        p = T[:, :3, 3]
        dp = p_goal[active] - p
        dw = rotation_vectors(R_goal[active] @ np.swapaxes(T[:, :3, :3], 1, 2))
        ep = np.sqrt(np.einsum("ki,ki->k", dp, dp))
        ew = np.sqrt(np.einsum("ki,ki->k", dw, dw))
        error = ep + ORIENTATION_WEIGHT * ew
        seen = best[active]
        stall = np.where(error < 0.99 * seen, 0, stalled[active] + 1)
        stalled[active] = stall
        better = error < seen
        if better.any():
            best[active[better]] = error[better]
            best_q[active[better]] = q[better]
        hit = (ep <= position_tolerance) & (ew <= orientation_tolerance)
        keep = ~hit & (stall < patience)
        if groups is not None and hit.any():
            solved[label[active[hit]]] = True
            keep &= ~solved[label[active]]
        if not keep.any():
            break
        # The step of every problem still running (those just finished are dropped below).
        scale = np.minimum(
            1.0,
            np.array([MAX_TRANSLATION, MAX_ROTATION])
            / np.maximum(np.stack([ep, ew], axis=1), 1e-12),
        )
        e = np.concatenate([dp * scale[:, :1], dw * scale[:, 1:]], axis=1)
        if irls is not None:  # IRLS on |dp| + 0.1 |ω|: position 1, orientation 0.1 |dp| / |ω|
            W2 = np.broadcast_to(w2, (len(active), 6)).copy()
            ratio = np.clip(ORIENTATION_WEIGHT * ep / np.maximum(ew, 1e-12), 1e-4, 1e4)
            W2[:, 3:] = np.where(irls[active], ratio, W2[:, 3])[:, None]
        else:
            W2 = w2
        J = J_s
        # the point Jacobian [J_v - [p] J_ω; J_ω]
        J[:, :3] -= np.swapaxes(cross(p[:, None, :], np.swapaxes(J_s[:, 3:], 1, 2)), 1, 2)
        lb = np.maximum(lower - q, -MAX_JOINT_STEP)
        ub = np.minimum(upper - q, MAX_JOINT_STEP)
        dq = box_step(J, e, W2, lb, ub)
        Q[active] = np.clip(q + dq, lower, upper)
        active = active[keep & (np.abs(dq).max(axis=1) >= 1e-12)]
        if active.size == 0:
            break
    if not recheck:
        return _errors(chain.fk(best_q), T_goals, best_q)
    return _recheck(robot, T_goals, best_q)


def box_step(J: NDArray, e: NDArray, W2: NDArray, lb: NDArray, ub: NDArray) -> NDArray:
    """``argmin |W(J dq - e)|² + λ|dq|²`` in the box ``[lb, ub]`` (``W2 = W²`` per row, (K, 6)),
    by a few active-set passes over the problems whose step leaves the box. ``W2`` may also be
    one (6,) row for all."""
    n = lb.shape[1]
    JW = J * W2[..., :, None]
    H = np.swapaxes(J, 1, 2) @ JW + DAMPING * np.eye(n)
    g = np.einsum("kri,kr->ki", JW, e)
    dq = np.linalg.solve(H, g[..., None])[..., 0]
    todo = np.flatnonzero(((dq < lb) | (dq > ub)).any(axis=1))
    if todo.size == 0:
        return dq
    H, g, lb_, ub_ = H[todo], g[todo], lb[todo], ub[todo]
    fixed = np.zeros((len(todo), n), dtype=bool)
    value = np.zeros((len(todo), n))
    eye = np.eye(n, dtype=bool)
    step = dq[todo]
    for _ in range(_ACTIVE_SET_PASSES):
        below, above = ~fixed & (step < lb_), ~fixed & (step > ub_)
        grad = np.einsum("kij,kj->ki", H, step) - g  # of ½ dq'H dq - g'dq
        # a joint fixed at a bound whose gradient points back inside is released
        release = fixed & (((value >= ub_) & (grad > 0.0)) | ((value <= lb_) & (grad < 0.0)))
        if not (below.any() or above.any() or release.any()):
            break
        fixed = (fixed & ~release) | below | above
        value = np.where(below, lb_, np.where(above, ub_, np.where(fixed, value, 0.0)))
        # the free joints solved with the fixed ones at their bounds: fixed rows and columns of
        # H become identity, the fixed columns' share moves to the right-hand side
        A = np.where(fixed[:, :, None] | fixed[:, None, :], eye, H)
        rhs = np.where(fixed, value, g - np.einsum("kij,kj->ki", H, value))
        step = np.linalg.solve(A, rhs[..., None])[..., 0]
    dq[todo] = step
    return np.clip(dq, lb, ub)


def _recheck(robot: Kinematic, T_goals: NDArray, Q: NDArray) -> BatchIkResult:
    """The errors of ``Q`` recomputed by the robot's own (MuJoCo) kinematics."""
    return _errors(np.array([robot.kinematics(q)[0] for q in Q]), T_goals, Q)


def _errors(T: NDArray, T_goals: NDArray, Q: NDArray) -> BatchIkResult:
    """The errors of the poses ``T`` (B, 4, 4) of ``Q`` from ``T_goals``."""
    position = np.linalg.norm(T[:, :3, 3] - T_goals[:, :3, 3], axis=1)
    orientation = rotation_angle(np.swapaxes(T[:, :3, :3], 1, 2) @ T_goals[:, :3, :3])
    return BatchIkResult(Q, position, orientation)
