"""The differential-IK QP of one row: the joint displacement that best reduces a pose error."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol

import daqp
import numpy as np
import qpsolvers
from numpy.typing import NDArray

from .._checks import check_positive, check_real
from ..errors import InvalidInputError, UnknownChoiceError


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

    def __post_init__(self) -> None:
        for name in ("position", "orientation", "damping"):
            check_positive(getattr(self, name), f"QpWeights.{name}")
        if not check_real(self.posture, "QpWeights.posture") >= 0.0:
            raise InvalidInputError(f"QpWeights.posture must be >= 0, got {self.posture!r}")

    @cached_property
    def task(self) -> NDArray:
        """The diagonal of the task weight ``W`` (6,): position, then orientation."""
        return np.array([self.position] * 3 + [self.orientation] * 3)


def check_rows(G: object, h: object, n: int, source: str) -> tuple[NDArray, NDArray]:
    """Return ``G dq <= h`` as float arrays of shapes (m, n) and (m,), else raise naming ``source``.

    The QP solvers are C code that reads ``G`` and ``h`` by the sizes they are told: a wrong shape
    would crash the process (``free(): invalid pointer``), so every caller checks first.

    Args:
        G: The constraint matrix, (m, n).
        h: The right-hand side, (m,).
        n: The number of joints (QP variables).
        source: What made the rows (a limit's name), for the message.

    Raises:
        InvalidInputError: For any other shape, a non-numeric or a NaN entry (``h`` may be +inf).
    """
    try:
        G = np.asarray(G, dtype=float)
        h = np.asarray(h, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{source}: G and h must be numeric arrays ({exc})") from exc
    if G.ndim != 2 or G.shape[1] != n or h.shape != (G.shape[0],):
        raise InvalidInputError(
            f"{source}: the rows G dq <= h must have G of shape (m, {n}) and h of shape (m,) "
            f"for {n} joints, got G {G.shape} and h {h.shape}"
        )
    if not (np.all(np.isfinite(G)) and not np.any(np.isnan(h))):
        raise InvalidInputError(f"{source}: G must be finite and h free of NaN")
    return G, h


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
    if G is not None:
        G, h = check_rows(G, h, n, "qp_step rows")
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
    if G is None or (np.size(G) == 0 and np.size(h) == 0):
        A = _NO_ROWS[n] if n < len(_NO_ROWS) else np.zeros((0, n))
        bu, bl = ub, lb
    else:
        G, h = check_rows(G, h, n, "daqp rows")
        A = np.ascontiguousarray(G)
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


class LegacyRowQP:
    """The row QP with the planner's call shape, on :func:`qp_step` (world-frame error).

    Args:
        robot: The robot.
        weights: The default QP weights.
        solver: The qpsolvers backend.
        rows: Extra rows ``G dq <= h`` at a configuration (obstacles), or None.
    """

    def __init__(
        self,
        robot: object,
        weights: QpWeights,
        solver: str,
        rows: InequalityRows | None = None,
    ) -> None:
        self.robot = robot
        self.weights = weights
        self.solver = solver
        self.rows = rows

    def inequalities(self, q: NDArray) -> tuple[NDArray, NDArray] | None:
        """The extra rows ``G dq <= h`` at ``q``, or None."""
        return None if self.rows is None else self.rows(q)

    def solve(
        self,
        q: NDArray,
        T_target: NDArray,
        lo: NDArray,
        hi: NDArray,
        posture: NDArray | None = None,
        weights: QpWeights | None = None,
    ) -> NDArray | None:
        """The displacement ``dq`` in ``[lo, hi]`` toward ``T_target`` from ``q``, or None."""
        from ..geometry.se3 import point_jacobian, pose_error

        T, J_s = self.robot.kinematics(q)
        G, h = self.inequalities(q) or (None, None)
        if G is not None:
            G, h = check_rows(G, h, len(q), f"the rows of {type(self.rows).__name__}")
        return qp_step(
            point_jacobian(T, J_s),
            pose_error(T, T_target),
            lo,
            hi,
            weights or self.weights,
            posture,
            solver=self.solver,
            G=G,
            h=h,
        )
