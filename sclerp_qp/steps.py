"""One step of each solver: the seed's pseudo-inverse B-matrix step and the differential-IK QP.

Frames: ``T_world_ee`` is the end-effector pose in the base (world) frame. ``J_s`` is the spatial
Jacobian, whose columns are the joint screw axes ``[v; w]`` carried by the adjoint of the joints
before them, so ``V_s = J_s(q) dq`` is the spatial twist: ``v_s`` is the velocity of the body point
at the world origin. The QP works with the *point* Jacobian of the end effector instead,
``v_ee = v_s + w x p_ee``, so that its position error is in metres at the hand.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol

import daqp
import numpy as np
import qpsolvers
from numpy.typing import NDArray

from .errors import UnknownChoiceError


def hat(w: NDArray) -> NDArray:
    """The skew-symmetric matrix ``[w]`` with ``[w] x = w x x``."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def rotation_vector(R: NDArray) -> NDArray:
    """The rotation vector ``theta * u`` of a rotation matrix (log of SO(3)), exact near pi."""
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = 0.5 * math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    cos = min(1.0, max(-1.0, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)))
    theta = math.atan2(s, cos)
    if theta < 1e-9:
        return 0.5 * w
    if math.pi - theta > 1e-4:
        return (theta / (2.0 * s)) * w
    # Near pi the skew part vanishes: take the axis from the symmetric part, sign from w.
    B = 0.5 * (R + R.T) - cos * np.eye(3)
    k = int(np.argmax(np.diag(B)))
    u = B[k] / math.sqrt(max(B[k, k], 1e-300))
    u /= np.linalg.norm(u)
    if u @ w < 0.0:
        u = -u
    return theta * u


def pose_error(T: NDArray, T_target: NDArray) -> NDArray:
    """The world-frame error ``[p_target - p; log(R_target R^T)]`` from ``T`` to ``T_target``."""
    e = np.empty(6)
    e[:3] = T_target[:3, 3] - T[:3, 3]
    e[3:] = rotation_vector(T_target[:3, :3] @ T[:3, :3].T)
    return e


def point_jacobian(T: NDArray, J_s: NDArray) -> NDArray:
    """The end-effector point Jacobian ``[J_v - [p] J_w; J_w]`` (world axes) from ``J_s``."""
    J = J_s.copy()
    J[:3] -= hat(T[:3, 3]) @ J_s[3:]
    return J


# --- the seed's step --------------------------------------------------------------------------


def quat_rate_jacobian(Q: NDArray) -> NDArray:
    """The seed's ``J_1(Q)`` (3x4) with ``w_s = 2 J_1(Q) dQ/dt`` for a scalar-first ``Q``."""
    q0, q1, q2, q3 = Q
    return np.array([[-q1, q0, -q3, q2], [-q2, q3, q0, -q1], [-q3, -q2, q1, q0]])


def gamma_jacobian(gamma: NDArray) -> NDArray:
    """The seed's ``J_2(gamma)`` (6x7) mapping ``d gamma/dt = [dp; dQ]`` to ``V_s = [v_s; w_s]``."""
    J1 = 2.0 * quat_rate_jacobian(gamma[3:])
    J2 = np.zeros((6, 7))
    J2[:3, :3] = np.eye(3)
    J2[:3, 3:] = hat(gamma[:3]) @ J1
    J2[3:, 3:] = J1
    return J2


def pinv_step(J_s: NDArray, gamma: NDArray, gamma_next: NDArray, beta: float = 1.0) -> NDArray:
    """The seed's joint update ``dq = beta * B(q) (gamma_next - gamma)``, ``B = J_s^+ J_2(gamma)``.

    Args:
        J_s: The spatial Jacobian at the current configuration (6 x n).
        gamma: The current pose as ``[p; Q]`` (7,).
        gamma_next: The next pose on the screw as ``[p; Q]``, ``Q`` on the same hemisphere.
        beta: The step gain (1 in the seed; kinlib uses 0.5).

    Returns:
        The joint displacement ``dq`` (n,).
    """
    B = np.linalg.pinv(J_s) @ gamma_jacobian(gamma)
    return beta * (B @ (gamma_next - gamma))


# --- the QP step ------------------------------------------------------------------------------


class InequalityRows(Protocol):
    """Extra linear constraints ``G dq <= h`` of the QP at a configuration ``q``.

    Returns ``(G, h)`` with ``G`` of shape (m, n), or None when no row is active at ``q``.
    """

    def __call__(self, q: NDArray) -> tuple[NDArray, NDArray] | None: ...


@dataclass(frozen=True)
class QpWeights:
    """Weights of the differential-IK QP.

    Attributes:
        position: Cost of a metre of end-effector position error.
        orientation: Cost of a radian of orientation error.
        damping: Levenberg-Marquardt damping on ``dq`` (keeps the QP strictly convex).
        posture: Cost of ``dq`` differing from the posture reference ``q_ref - q``; small, so
            that it acts in the task's null space.
    """

    position: float = 1.0
    orientation: float = 0.5
    damping: float = 1e-6
    posture: float = 1e-3

    @cached_property
    def task(self) -> NDArray:
        """The diagonal of the task weight ``W`` (6,): position, then orientation."""
        return np.array([self.position] * 3 + [self.orientation] * 3)


def qp_step(
    J: NDArray,
    e: NDArray,
    lb: NDArray,
    ub: NDArray,
    weights: QpWeights,
    dq_ref: NDArray | None = None,
    solver: str = "daqp",
    G: NDArray | None = None,
    h: NDArray | None = None,
) -> NDArray | None:
    r"""Solve the differential-IK QP of one step.

    .. math::

        \min_{dq} \tfrac12 \|W (J dq - e)\|^2 + \tfrac{\lambda}{2}\|dq\|^2
            + \tfrac{w_p}{2}\|dq - dq_{ref}\|^2
        \quad \text{s.t.} \quad lb \le dq \le ub,\; G dq \le h

    This is mink's ``solve_ik`` with a ``FrameTask`` (world-frame error), ``DampingTask``,
    ``PostureTask``, and the ``ConfigurationLimit`` and ``VelocityLimit`` merged into the box
    ``[lb, ub]``, assembled without mink's per-call overhead. The solution is clipped to the box,
    so a solver's tolerance (OSQP's ADMM) cannot carry a row outside the limits.

    Args:
        J: Task Jacobian (6 x n), point Jacobian of the end effector.
        e: Task error (6,), ``[dp; dtheta]`` in world axes.
        lb: Lower bound on ``dq`` (n,).
        ub: Upper bound on ``dq`` (n,).
        weights: The QP weights.
        dq_ref: Posture displacement reference (n,), or None for no posture term.
        solver: A qpsolvers backend name.
        G: Optional extra inequality rows (m x n).
        h: Their right-hand side (m,).

    Returns:
        The joint displacement ``dq``, or None if the solver found no solution.
    """
    n = J.shape[1]
    w = weights.task
    WJ = w[:, None] * J
    H = WJ.T @ WJ
    c = -(WJ.T @ (w * e))
    reg = weights.damping + (weights.posture if dq_ref is not None else 0.0)
    H.flat[:: n + 1] += reg
    if dq_ref is not None:
        c -= weights.posture * dq_ref
    if solver == "daqp":
        x = _solve_daqp(H, c, lb, ub, G, h)
    else:
        with warnings.catch_warnings():  # qpsolvers' dense-to-sparse notes, osqp's deprecations
            warnings.simplefilter("ignore")
            x = qpsolvers.solve_qp(
                H, c, G=G, h=h, lb=lb, ub=ub, solver=solver, **_SOLVER_OPTIONS.get(solver, {})
            )
    if x is None:
        return None
    return np.clip(x, lb, ub)


_SOLVER_OPTIONS: dict[str, dict[str, object]] = {
    # ADMM stops at 1e-3 by default, which makes each step 30% wrong. (Polishing would print a
    # line to C stdout on every solve.)
    "osqp": {"eps_abs": 1e-9, "eps_rel": 1e-9, "polish": False, "max_iter": 20_000},
}

_NO_ROWS = [np.zeros((0, n)) for n in range(33)]


def _solve_daqp(
    H: NDArray, c: NDArray, lb: NDArray, ub: NDArray, G: NDArray | None, h: NDArray | None
) -> NDArray | None:
    """DAQP called directly: the box as simple bounds, ``G dq <= h`` as general rows."""
    n = H.shape[0]
    if G is None or len(G) == 0:
        A = _NO_ROWS[n] if n < len(_NO_ROWS) else np.zeros((0, n))
        bu, bl = ub, lb
    else:
        A = np.ascontiguousarray(G, dtype=float)
        bu = np.concatenate([ub, h])
        bl = np.concatenate([lb, np.full(len(h), -1e30)])
    sense = np.zeros(len(bu), dtype=np.intc)
    x, _, exitflag, _ = daqp.solve(H, c, A, bu, bl, sense)
    return x if exitflag > 0 else None


def check_solver(solver: str) -> str:
    """Return ``solver`` if qpsolvers has it installed, else raise listing the installed ones."""
    if solver not in qpsolvers.available_solvers:
        raise UnknownChoiceError("QP solver", solver, qpsolvers.available_solvers)
    return solver
