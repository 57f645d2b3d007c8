r"""The one loop that drives a configuration toward a pose: row QP after row QP, inside a box.

Every place that moves ``q`` until ``T_world_ee(q)`` reaches a pose (a tracker row, the goal IK,
a repaired path's last rows, the continuation of the screw's branch) is :func:`drive`: from
``q_0``, solve the row QP toward the target,

.. math::

    q_{k+1} = \mathrm{clip}_{[lo, hi]}(q_k + dq_k), \qquad
    dq_k = \arg\min \text{(the row QP of } q_k \text{ toward } T_\text{target}),

until the pose is within the tolerances, the error stops shrinking (:class:`Stall`), a step
vanishes, or the solves are spent. :func:`converge` appends rows, each one :func:`drive` within
the step box of the row before, until the goal is reached.

One tolerance rule (:class:`Tolerance`): a loop toward a pose on the way stops at the plan's
tolerances; a loop that ends at the goal itself (the goal configurations, a path's last rows)
stops at :data:`FINAL_MARGIN` of them, so that the last row reaches the goal with margin.
Errors are the world-frame position distance and rotation angle of
:func:`~sclerp_qp.geometry.se3.pose_error`, as every figure of a result.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple, Protocol

import mujoco
import numpy as np
from numpy.typing import NDArray

from ..geometry.se3 import ORIENTATION_WEIGHT, pose_error
from .weights import QpWeights

FINAL_MARGIN = 0.1
"""A loop that ends at the goal stops at this fraction of the tolerances (the goal IK's tenth;
a third for every loop moved the goal configurations enough to change the path repair's result
on a few cases, measured)."""

MAX_TRANSLATION, MAX_ROTATION = 0.2, 0.5
"""With ``far``, each solve targets a pose at most this far (m, rad) toward the target."""

SMALLEST_STEP = 1e-12
"""A solve whose largest joint change is below this (rad or m) ends the loop."""


class RowSolver(Protocol):
    """The differential-IK QP of one row (see :class:`sclerp_qp.ik.row_qp.RowQP`)."""

    def solve(
        self,
        q: NDArray,
        T_target: NDArray,
        lo: NDArray,
        hi: NDArray,
        posture: NDArray | None = None,
        weights: QpWeights | None = None,
        origin: NDArray | None = None,
    ) -> NDArray | None: ...

    def inequalities(
        self, q: NDArray, margin_scale: float = 1.0
    ) -> tuple[NDArray, NDArray] | None: ...


Kinematics = Callable[[NDArray], "tuple[NDArray, NDArray]"]
"""``kinematics(q) -> (T_world_ee, J_s)``, e.g. ``robot.kinematics``."""

Posture = Callable[[NDArray, NDArray, NDArray], "NDArray | None"]
"""``posture(q, T_world_ee, J_s) -> dq_ref``: the posture displacement of a solve, or None."""


class RowBox(NamedTuple):
    """A joint box ``lo <= q <= hi``, e.g. the limits intersected with the step around a row."""

    lo: NDArray
    hi: NDArray

    @classmethod
    def around(cls, q: NDArray, lower: NDArray, upper: NDArray, step: NDArray) -> RowBox:
        """The box of the row after ``q``: the limits intersected with ``q +- step``."""
        return cls(np.maximum(lower, q - step), np.minimum(upper, q + step))


class Tolerance(NamedTuple):
    """A pose is reached within ``position`` (m) and ``orientation`` (rad).

    Attributes:
        position: The largest position distance (m).
        orientation: The largest rotation angle (rad).
    """

    position: float
    orientation: float

    @property
    def final(self) -> Tolerance:
        """The tolerance a loop that ends at the goal stops at (:data:`FINAL_MARGIN` of this)."""
        return Tolerance(FINAL_MARGIN * self.position, FINAL_MARGIN * self.orientation)

    def met(self, position: float, orientation: float) -> bool:
        """True if both errors are within the tolerance."""
        return position <= self.position and orientation <= self.orientation


class Stall(NamedTuple):
    """When the error has stopped shrinking: ``patience`` solves in a row without reaching
    ``gain`` times the best error so far."""

    gain: float
    patience: int


BINDS = Stall(0.5, 1)
"""A solve that does not halve the error: the box binds, more solves won't help."""

NEVER = Stall(math.inf, 1)
"""No stall: every solve runs (a row far from its target, where the QP's step may trade a
little of the combined error for its own weighted one)."""


class Approach(NamedTuple):
    """What :func:`drive` reached.

    Attributes:
        q: The last iterate (or with ``keep_best`` the one of smallest combined error), inside
            the box.
        reached: True if ``q`` is within the tolerance of the target.
        solves: Row QP solves spent.
        error_before: The combined error at ``q_0`` (position + 0.1 m/rad orientation, m).
        position_error: ``|p(q) - p_target|`` (m).
        orientation_error: The angle between ``R(q)`` and ``R_target`` (rad).
    """

    q: NDArray
    reached: bool
    solves: int
    error_before: float
    position_error: float
    orientation_error: float

    @property
    def error(self) -> float:
        """The combined error at ``q``, position + 0.1 m/rad orientation (m)."""
        return self.position_error + ORIENTATION_WEIGHT * self.orientation_error


def toward(T: NDArray, T_goal: NDArray, e: NDArray, ep: float, ew: float) -> NDArray:
    """``T_goal``, or a pose at most :data:`MAX_TRANSLATION` and :data:`MAX_ROTATION` from ``T``
    toward it (``e = [dp; w]`` the world-frame error from ``T`` to ``T_goal``, norms ``ep, ew``):
    far from the goal this keeps the linearisation honest."""
    s_p = min(1.0, MAX_TRANSLATION / max(ep, 1e-12))
    s_w = min(1.0, MAX_ROTATION / max(ew, 1e-12))
    if s_p >= 1.0 and s_w >= 1.0:
        return T_goal
    T_step = np.eye(4)
    T_step[:3, 3] = T[:3, 3] + s_p * e[:3]
    if s_w >= 1.0:
        T_step[:3, :3] = T_goal[:3, :3]
    else:
        quat, turn = np.empty(4), np.empty(9)
        mujoco.mju_axisAngle2Quat(quat, e[3:] / ew, s_w * ew)
        mujoco.mju_quat2Mat(turn, quat)
        T_step[:3, :3] = turn.reshape(3, 3) @ T[:3, :3]
    return T_step


def drive(
    row: RowSolver,
    kinematics: Kinematics,
    q0: NDArray,
    T_target: NDArray,
    tol: Tolerance,
    box: RowBox | Callable[[NDArray], RowBox],
    max_solves: int,
    *,
    stall: Stall = BINDS,
    posture: Posture | None = None,
    weights: QpWeights | None = None,
    far: bool = False,
    origin: NDArray | None = None,
    keep_best: bool = False,
) -> Approach:
    """Drive ``T_world_ee`` from ``q0`` to ``T_target`` by row QPs (see the module docstring).

    Args:
        row: The row QP (the plan's, counted against its budget, or one of its own).
        kinematics: ``q -> (T_world_ee, J_s)``.
        q0: The start configuration (n,), inside ``box``.
        T_target: The target pose ``T_world_ee`` (4x4).
        tol: Stop once the pose is within this.
        box: A fixed :class:`RowBox` (one row: the row QP's limits bound the whole displacement
            from ``q0``), or ``box(q) -> RowBox`` around each iterate (each solve a row).
        max_solves: The most row QP solves.
        stall: When the error has stopped shrinking.
        posture: The posture displacement of each solve, or None.
        weights: The row QP's weights (its own by default).
        far: Each solve targets a pose at most 0.2 m and 0.5 rad toward ``T_target``
            (:func:`toward`).
        origin: Where the row started, with a fixed box (``q0`` if None): the row QP's limits
            bound the displacement from there.
        keep_best: Return the best iterate (the smallest combined error) and judge the stall
            against it; else the last iterate, the stall judged against the one before (a row
            of a path: the QP's step may trade a little of the combined error on the way).
    """
    fixed = isinstance(box, RowBox)
    start = (q0 if origin is None else origin) if fixed else None
    q = q0
    best, reference, before, solves, stalled = None, np.inf, np.inf, 0, 0
    while True:
        T, J_s = kinematics(q)
        e = pose_error(T, T_target)
        ep, ew = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
        error = ep + ORIENTATION_WEIGHT * ew
        if solves == 0:
            before = error
        if tol.met(ep, ew):
            return Approach(q, True, solves, before, ep, ew)
        stalled = 0 if error < stall.gain * reference else stalled + 1
        last = Approach(q, False, 0, before, ep, ew)
        if best is None or error < best.error:  # an overflowing error (inf) is still an iterate
            best = last
        reference = best.error if keep_best else error
        if solves >= max_solves or stalled >= stall.patience:
            break
        lo, hi = box if fixed else box(q)
        target = toward(T, T_target, e, ep, ew) if far else T_target
        ref = None if posture is None else posture(q, T, J_s)
        dq = row.solve(q, target, lo - q, hi - q, ref, weights, start)
        solves += 1
        if dq is None or np.abs(dq).max() < SMALLEST_STEP:
            break
        q = np.clip(q + dq, lo, hi)
    return (best if keep_best else last)._replace(solves=solves)


def converge(
    row: RowSolver,
    kinematics: Kinematics,
    q0: NDArray,
    T_goal: NDArray,
    tol: Tolerance,
    box_of: Callable[[NDArray], RowBox],
    max_rows: int,
    max_solves: int = 4,
    posture: Posture | None = None,
    weights: QpWeights | None = None,
    stall: Stall = BINDS,
) -> tuple[list[NDArray], int, bool]:
    """Rows after ``q0`` that converge on ``T_goal``, each one :func:`drive` in ``box_of`` of
    the row before; ``(rows, solves, reached)``, the rows without ``q0``. Stops at the first row
    that reaches the goal, at one that does not move, or after ``max_rows``."""
    rows: list[NDArray] = []
    q, solves = q0, 0
    for _ in range(max_rows):
        got = drive(
            row,
            kinematics,
            q,
            T_goal,
            tol,
            box_of(q),
            max_solves,
            stall=stall,
            posture=posture,
            weights=weights,
        )
        solves += got.solves
        if got.reached and got.solves == 0:
            return rows, solves, True
        if np.array_equal(got.q, q):  # the row does not move: more rows won't
            return rows, solves, False
        q = got.q
        rows.append(q.copy())
        if got.reached:
            return rows, solves, True
    return rows, solves, False
