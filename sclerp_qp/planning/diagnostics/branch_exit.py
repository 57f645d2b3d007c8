r"""Where the screw's own branch from ``q_start`` leaves the limits: a deviation shown to be forced.

Every pose of a screw may be reachable inside the limits while no path inside the limits follows
the screw: the configurations that reach the poses lie on branches the start is not on. For an
arm *without redundancy* for the motion (``n`` joints, a point Jacobian of rank ``n`` along the
way) this can be shown. A path ``q(tau)`` that follows the screw, ``FK(q(tau)) = T(tau)`` with
``q(0) = q_start``, solves

.. math::

    J(q) \, \dot q = \mathcal{V}(\tau),

with ``J`` the end-effector point Jacobian (world axes) and ``V`` the screw's twist; with ``J``
of full column rank ``n`` the solution is unique (the implicit function theorem). So the
continuation of ``q_start`` along the screw, without limits, *is* the only path that follows the
screw; if it leaves the limits at ``tau*``, every path inside the limits leaves the screw there.

:func:`screw_branch_exit` computes that continuation: Gauss-Newton on the pose error (the pose
loop, :func:`~sclerp_qp.ik.pose_loop.drive`, on an undamped row QP without limits, to the final
margin of the plan's tolerances) at each step of tau, started from the previous configuration
moved along the last step's joint rate (a secant predictor). Steps are sized from the last one's
joint change
so that no joint moves more than :data:`MAX_JOINT_STEP` between them, and halved when Newton does
not converge. It claims an exit only when every configuration up to it was well conditioned (the
Jacobian's smallest singular value at least :data:`CONDITIONING` times its largest): near a
singularity branches meet, and uniqueness is not shown.

A redundant arm (``n > 6``, or ``rank J < n`` at the start) gets no claim. How *far* the paths
inside the limits must leave the screw is not shown here; the planner's path is an upper bound.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...geometry.screw import ScrewMotion
from ...geometry.se3 import point_jacobian
from ...ik.pose_loop import RowBox, Tolerance, drive
from ...ik.row_qp import RowQP
from ...ik.weights import QpWeights
from ...robot.robot import Robot

MAX_JOINT_STEP = 0.1
"""The largest joint change between two steps of the continuation (rad or m)."""

CONDITIONING = 1e-3
"""The smallest ratio of the Jacobian's smallest to largest singular value along the way."""

_NEWTON_ITERATIONS = 6
_NEWTON_MOVE = 1.0  # the most a joint moves in one Newton step (rad or m)
_SMALLEST_DTAU = 1e-6
_BISECTIONS = 8


class BranchExit(NamedTuple):
    """Where the only path that follows the screw from ``q_start`` leaves the joint limits.

    Attributes:
        tau: The screw parameter at which the first joint reaches its limit.
        joint: That joint's index.
        name: Its name.
        side: ``"lower"`` or ``"upper"``.
    """

    tau: float
    joint: int
    name: str
    side: str

    def sentence(self) -> str:
        """The result message's account of it."""
        return (
            f"no path inside the limits follows the screw past tau = {self.tau:.2f}: the arm has "
            f"no redundancy for this motion, and the only configurations along the screw that "
            f"continue from q_start take joint {self.name!r} past its {self.side} limit there"
        )


def screw_branch_exit(
    robot: Robot,
    motion: ScrewMotion,
    q_start: NDArray,
    lower: NDArray,
    upper: NDArray,
    tolerance: Tolerance,
) -> BranchExit | None:
    """The first tau where the continuation of ``q_start`` along the screw leaves the limits.

    Args:
        robot: The robot; ``robot.kinematics(q)`` gives ``T_world_ee`` and the spatial Jacobian.
        motion: The screw ``T(tau)``, with ``T(0)`` the pose of ``q_start``.
        q_start: The start configuration (n,), inside the limits.
        lower: The lower joint limits (n,).
        upper: The upper joint limits (n,).
        tolerance: The plan's tolerance; each Newton correction converges to its final margin.

    Returns:
        The exit, or None when nothing is shown: the arm is redundant for the motion, the
        continuation stays inside the limits up to ``tau = 1``, or it comes near a singularity
        (or cannot be followed) before it leaves the limits.
    """
    q = np.asarray(q_start, dtype=float)
    if q.size > 6:
        return None
    newton = _Newton(robot, tolerance.final)
    start = newton(q, motion.at(0.0))
    if start is None or not _well_conditioned(start[1]):
        return None
    tau, dtau, rate = 0.0, 1.0 / 64.0, np.zeros_like(q)
    while tau < 1.0:
        t = min(1.0, tau + dtau)
        step = newton(q + rate * (t - tau), motion.at(t))
        change = np.inf if step is None else float(np.max(np.abs(step[0] - q)))
        if change > MAX_JOINT_STEP:
            dtau *= 0.5
            if dtau < _SMALLEST_DTAU:
                return None
            continue
        q_next, J = step
        if not _well_conditioned(J):
            return None
        if np.any((q_next < lower) | (q_next > upper)):
            return _exit(robot, newton, motion, q, tau, t, lower, upper)
        rate = (q_next - q) / (t - tau)
        dtau = (t - tau) * min(2.0, 0.8 * MAX_JOINT_STEP / max(change, 1e-12))
        q, tau = q_next, t
    return None


def _exit(
    robot: Robot,
    newton: _Newton,
    motion: ScrewMotion,
    q_inside: NDArray,
    tau_inside: float,
    tau_outside: float,
    lower: NDArray,
    upper: NDArray,
) -> BranchExit | None:
    """Bisect the step that left the limits; the joint that leaves first and its side."""
    step = newton(q_inside, motion.at(tau_outside))
    if step is None:
        return None
    q_out = step[0]
    for _ in range(_BISECTIONS):
        mid = 0.5 * (tau_inside + tau_outside)
        step = newton(q_inside, motion.at(mid))
        if step is None:
            break
        q_mid = step[0]
        if np.any((q_mid < lower) | (q_mid > upper)):
            tau_outside, q_out = mid, q_mid
        else:
            tau_inside, q_inside = mid, q_mid
    excess = np.maximum(lower - q_out, q_out - upper)
    joint = int(np.argmax(excess))
    side = "lower" if q_out[joint] < lower[joint] else "upper"
    return BranchExit(tau_outside, joint, robot.names[joint], side)


class _Newton:
    """Gauss-Newton on the pose error without limits: the pose loop
    (:func:`~sclerp_qp.ik.pose_loop.drive`) on an undamped row QP, each step within
    :data:`_NEWTON_MOVE` of the iterate."""

    def __init__(self, robot: Robot, tolerance: Tolerance) -> None:
        self.robot, self.tolerance = robot, tolerance
        self.row = RowQP(robot, QpWeights(position=1.0, orientation=1.0, damping=0.0, posture=0.0))

    def __call__(self, q: NDArray, T_target: NDArray) -> tuple[NDArray, NDArray] | None:
        """The converged configuration and its point Jacobian, or None if it does not converge."""
        got = drive(
            self.row,
            self.robot.kinematics,
            q,
            T_target,
            self.tolerance,
            lambda x: RowBox(x - _NEWTON_MOVE, x + _NEWTON_MOVE),
            _NEWTON_ITERATIONS,
        )
        if not got.reached:
            return None
        return got.q, point_jacobian(*self.robot.kinematics(got.q))


def _well_conditioned(J: NDArray) -> bool:
    """``J`` has full column rank, its singular values within :data:`CONDITIONING`."""
    s = np.linalg.svd(J, compute_uv=False)
    return len(s) == J.shape[1] and s[-1] >= CONDITIONING * s[0]
