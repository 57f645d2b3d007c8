"""The screw tracker: rows along ``T(tau) = sclerp(T_start, T_goal, tau)``, each a row QP.

Each row targets the next tau; up to four QP solves (the row's displacement bounded by the
per-joint step, :func:`~sclerp_qp.ik.pose_loop.drive`) bring the pose within the tolerances
(their final margin at the goal). A target that cannot be reached halves the tau increment and
is retried from the same row; six halvings mean the screw is blocked there. The repairs
(:mod:`.repairs`) reuse :func:`converge` (rows onto a fixed pose).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..geometry.screw import ScrewMotion, screw_distance
from ..geometry.se3 import point_jacobian
from ..ik.pose_loop import Posture, RowBox, drive
from ..ik.pose_loop import converge as converge_rows
from ..ik.weights import QpWeights
from .context import BudgetExhausted, PlanContext
from .options import Progress

ESCAPES = 6
"""Escape rows a blocked, steered tracker may take before it gives up."""

ROW_SOLVES = 4
"""The most row QP solves of one row toward its target."""

MAX_SCREW_ROWS = 10**6
"""The most rows :func:`screw_rows` plans along one screw (a goal absurdly far away)."""


@dataclass
class Track:
    """The outcome of one tracking attempt: its rows, how far along the screw, QP solves spent."""

    rows: list[NDArray]
    tau: float
    iterations: int
    exhausted: bool = False

    @property
    def done(self) -> bool:
        """True if the rows reach the goal."""
        return self.tau >= 1.0


def screw_rows(T_start: NDArray, T_goal: NDArray) -> int:
    """Rows that put consecutive targets at most 1 cm and 0.03 rad apart (at most
    :data:`MAX_SCREW_ROWS`; an overflowing distance counts as that many)."""
    dist = screw_distance(T_start, T_goal)
    rows = max(1.0, dist.translation / 0.01, dist.angle / 0.03)
    return int(np.ceil(rows)) if rows < MAX_SCREW_ROWS else MAX_SCREW_ROWS


def track(
    ctx: PlanContext,
    q0: NDArray,
    T_start: NDArray,
    T_goal: NDArray,
    q_goal: NDArray | None = None,
) -> Track:
    """Follow ``sclerp(T_start, T_goal, tau)`` from ``q0``; stop at tau = 1 or where it sticks.

    With a goal configuration ``q_goal`` the redundancy is steered toward it (a posture term
    projected into the task's null space), and a blocked screw gets up to :data:`ESCAPES` escape
    rows: hold the current target while pulling the posture toward ``q_goal`` with a growing
    weight, which can get an arm out of a stretched or limit-pinned start.

    Every row attempt costs at least one of ``max_iterations`` (a target reached without a solve
    too), so the loop ends however small the tau increment; the plan's QP budget
    (:class:`~.context.BudgetedRow`) ends it as ``exhausted``.
    """
    opts = ctx.opts
    tol = ctx.tolerance
    motion = ScrewMotion.between(T_start, T_goal)
    dtau_max = 1.0 / screw_rows(T_start, T_goal)
    dtau, escapes = dtau_max, 0
    q, tau, iterations = q0.copy(), 0.0, 0
    rows = [q.copy()]
    report, reported = ctx.progress, 0.0
    try:
        if q_goal is not None:
            rows += self_motion(ctx, q0, T_start, q_goal)
            q = rows[-1].copy()
        while tau < 1.0 and iterations < opts.max_iterations:
            if report is not None and tau >= reported + 0.01:
                report(Progress("screw", tau))
                reported = tau
            tau_next = min(1.0, tau + dtau)
            box = ctx.bounds.box(q)
            T_target = motion.at(tau_next)
            row_tol = tol.final if tau_next >= 1.0 else tol
            posture = None if q_goal is None else _steer(ctx, q, box, q_goal)
            row = drive(
                ctx.row,
                ctx.robot.kinematics,
                q,
                T_target,
                row_tol,
                box,
                ROW_SOLVES,
                posture=posture,
            )
            solves = row.solves
            if not row.reached and q_goal is not None:
                row = drive(ctx.row, ctx.robot.kinematics, q, T_target, row_tol, box, ROW_SOLVES)
                solves += row.solves
            iterations += max(1, solves)
            if row.reached:
                q, tau = row.q, tau_next
                rows.append(q.copy())
                dtau, escapes = min(dtau_max, 1.5 * dtau), 0
            elif escapes and row.error < 0.9 * row.error_before:
                q = row.q  # off the screw after an escape: a row that closes part of the gap
                rows.append(q.copy())
            elif dtau > dtau_max / 64.0:
                dtau *= 0.5
            elif q_goal is not None and escapes < ESCAPES:
                q = escape(ctx, q, motion.at(tau), box, q_goal, 1e-3 * 2.0**escapes)
                rows.append(q.copy())
                iterations += 1
                dtau, escapes = dtau_max, escapes + 1
            else:
                break
    except BudgetExhausted:
        return Track(rows, tau, iterations, exhausted=True)
    return Track(rows, tau, iterations, exhausted=tau < 1.0 and iterations >= opts.max_iterations)


def _steer(ctx: PlanContext, q_row: NDArray, box: RowBox, q_goal: NDArray) -> Posture:
    """The posture of a row steered toward ``q_goal``: the null-space part of the way there,
    scaled to half the row's box so that the box rarely binds (where it binds, the posture would
    bias the task, and the tracker retries without it)."""
    half = 0.5 * np.minimum(box.hi - q_row, q_row - box.lo).min()

    def posture(q: NDArray, T: NDArray, J_s: NDArray) -> NDArray:
        r = null_space(point_jacobian(T, J_s), ctx.opts.weights) @ (q_goal - q)
        return r * min(1.0, half / max(np.abs(r).max(), 1e-12))

    return posture


def self_motion(
    ctx: PlanContext, q0: NDArray, T_hold: NDArray, q_goal: NDArray, max_rows: int = 40
) -> list[NDArray]:
    """Rows that hold ``T_hold`` while the redundancy moves toward ``q_goal`` (its null space).

    A stretched arm has a self-motion (upper-arm and forearm rolls are coaxial) that decides which
    way the elbow will bend; taking it before the screw starts lets the tracker follow the screw
    on the branch of ``q_goal``. Stops when the null-space part of ``q_goal - q`` stops shrinking.
    """
    rows: list[NDArray] = []
    q, remaining = q0, np.inf
    for _ in range(max_rows):
        T, J_s = ctx.robot.kinematics(q)
        r = null_space(point_jacobian(T, J_s), ctx.opts.weights) @ (q_goal - q)
        size = float(np.abs(r).max())
        if size < 1e-3 or size > 0.98 * remaining:
            break
        remaining = size
        box = ctx.bounds.box(q)
        dq = ctx.row.solve(q, T_hold, box.lo - q, box.hi - q, r)
        if dq is None:
            break
        q = np.clip(q + dq, box.lo, box.hi)
        rows.append(q.copy())
    return rows


def escape(
    ctx: PlanContext,
    q: NDArray,
    T_hold: NDArray,
    box: RowBox,
    q_goal: NDArray,
    posture: float,
) -> NDArray:
    """One row that holds ``T_hold`` as well as it can while pulling the posture to ``q_goal``."""
    lo, hi = box.lo - q, box.hi - q
    weights = replace(ctx.opts.weights, posture=posture)
    dq = ctx.row.solve(q, T_hold, lo, hi, np.clip(q_goal - q, lo, hi), weights)
    return q if dq is None else np.clip(q + dq, box.lo, box.hi)


def converge(
    ctx: PlanContext, rows: list[NDArray], T_goal: NDArray, iterations: int, max_rows: int
) -> Track:
    """Append rows from ``rows[-1]`` that converge on ``T_goal`` (:func:`~sclerp_qp.ik.pose_loop.
    converge` at the final tolerance)."""
    more, solves, reached = converge_rows(
        ctx.row,
        ctx.robot.kinematics,
        rows[-1],
        T_goal,
        ctx.tolerance.final,
        ctx.bounds.box,
        max_rows,
        ROW_SOLVES,
    )
    return Track(rows + more, 1.0 if reached else 0.0, iterations + solves)


def null_space(J: NDArray, weights: QpWeights) -> NDArray:
    """The projector ``I - J_w^+ J_w`` onto the null space of the weighted task Jacobian."""
    Jw = weights.task[:, None] * J
    return np.eye(J.shape[1]) - Jw.T @ np.linalg.solve(Jw @ Jw.T + 1e-10 * np.eye(6), Jw)
