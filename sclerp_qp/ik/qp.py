"""The differential-IK QP of one row: the joint displacement that best reduces a pose error."""

from __future__ import annotations

from typing import Protocol

from numpy.typing import NDArray

from .solvers import check_rows, check_solver, solve_box_qp
from .weights import QpWeights

__all__ = ["InequalityRows", "QpWeights", "check_rows", "check_solver", "qp_step"]


class InequalityRows(Protocol):
    """Extra linear constraints ``G dq <= h`` of the QP at a configuration ``q``.

    Returns ``(G, h)`` with ``G`` of shape (m, n), or None when no row is active at ``q``.
    """

    def __call__(self, q: NDArray) -> tuple[NDArray, NDArray] | None: ...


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

    The error ``e`` is the world-frame ``[dp; log(R_t R^T)]`` of
    :func:`~sclerp_qp.geometry.se3.pose_error`, *not* mink's ``FrameTask`` error (the body-frame
    right-minus ``log(T^-1 T_target)``); :class:`~sclerp_qp.ik.row_qp.RowQP` is the row QP built
    from mink's tasks and limits. The solution is clipped to the box, so a solver's tolerance
    (OSQP's ADMM) cannot carry a row outside the limits.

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
    return solve_box_qp(H, c, lb, ub, G, h, solver)
