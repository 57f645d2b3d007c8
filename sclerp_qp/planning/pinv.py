"""The seed paper's pseudo-inverse step ``dq = beta B(q) (gamma_next - gamma)``, B = J_s^+ J_2."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..geometry.so3 import hat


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
