"""The seed paper's pseudo-inverse step ``dq = beta B(q) (gamma_next - gamma)``, B = J_s^+ J_2."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..geometry.dualquat import (
    _dq_conj,
    _dq_exp,
    _dq_from_transform,
    _dq_log,
    _dq_mul,
    _dq_to_pose,
    _dq_to_transform,
)
from ..geometry.screw import get_schedule, screw_distance
from ..geometry.se3 import pose_error
from ..geometry.so3 import hat
from ..robot.kinematic import Kinematic
from .context import Draft
from .options import PlanOptions

DIVERGENCE_STEP = np.pi
"""A ``pinv`` row that moves a joint farther than this (rad or m) means the iteration diverged
(a singularity or a goal out of reach): the plan stops there with status ``diverged``."""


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


def _gamma(A: NDArray) -> NDArray:
    """The seed's ``gamma = [p; Q]`` of a unit dual quaternion."""
    p, Q = _dq_to_pose(A)
    return np.concatenate([p, Q])


def plan_pinv(robot: Kinematic, q0: NDArray, T_goal: NDArray, opts: PlanOptions) -> Draft:
    """The seed's steps 0-7; limits are not enforced (the result checks them).

    The iteration stops as diverged when a row would move a joint farther than
    :data:`DIVERGENCE_STEP` or produce a non-finite value (the poses are combined unchecked, so a
    goal far away cannot fail a unit-norm check on rounding).
    """
    schedule = get_schedule(opts.schedule)
    A_f = _dq_from_transform(T_goal)
    q = q0.copy()
    T = robot.kinematics(q)[0]
    initial = screw_distance(T, T_goal)
    tau = schedule.initial_tau
    rows = [q.copy()]
    for _ in range(opts.max_iterations):
        if close(T, T_goal, opts):
            return Draft(rows, len(rows) - 1)
        A = _dq_from_transform(T)
        A_next = _dq_mul(A, _dq_exp(tau * _dq_log(_dq_mul(_dq_conj(A), A_f))))
        gamma, gamma_next = _gamma(A), _gamma(A_next)
        if gamma[3:] @ gamma_next[3:] < 0.0:
            gamma_next[3:] *= -1.0
        with np.errstate(all="ignore"):
            dq = pinv_step(robot.kinematics(q)[1], gamma, gamma_next, opts.beta)
        if not (np.all(np.isfinite(dq)) and np.isfinite(tau)):
            note = f"the pseudo-inverse step diverged at row {len(rows)} (non-finite values)"
            return Draft(rows, len(rows) - 1, note=note, diverged=True)
        j = int(np.argmax(np.abs(dq)))
        if abs(dq[j]) > DIVERGENCE_STEP:
            note = (
                f"the pseudo-inverse step diverged at row {len(rows)}: joint {robot.names[j]!r} "
                f"would move {dq[j]:.3g} in one row (more than {DIVERGENCE_STEP:.4g})"
            )
            return Draft(rows, len(rows) - 1, note=note, diverged=True)
        q = q + dq
        step = screw_distance(T, _dq_to_transform(A_next))
        T = robot.kinematics(q)[0]
        rows.append(q.copy())
        tau = schedule.next_tau(tau, screw_distance(T, T_goal), initial, step)
    return Draft(rows, len(rows) - 1, exhausted=not close(T, T_goal, opts))


def close(T: NDArray, T_goal: NDArray, opts: PlanOptions) -> bool:
    """True if ``T`` is within the tolerances of ``T_goal``."""
    e = pose_error(T, T_goal)
    return bool(
        np.linalg.norm(e[:3]) <= opts.position_tolerance
        and np.linalg.norm(e[3:]) <= opts.orientation_tolerance
    )
