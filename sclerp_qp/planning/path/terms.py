"""The SQP's model of a path: every waypoint's pose error and its linearisation.

For waypoint ``k`` with joints ``q_k`` and screw parameter ``tau_k`` the error is the world-frame
``e_k = [p(tau_k) - p_k; log(R(tau_k) R_k^T)]`` and the optimised measure
``c_k = |e_p| + w |e_w|`` (``w`` the problem's orientation weight, m/rad).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...geometry.so3 import cross, left_jacobian_inverse, rotation_vectors
from ...robot.poe import batch_kinematics
from .problem import PathProblem


class Terms(NamedTuple):
    """Every waypoint's error and its linearisation at the current iterate."""

    e: NDArray  # (K, 6) world-frame error [p(tau) - p; log(R(tau) R^T)]
    c: NDArray  # (K,) combined error |e_p| + w |e_w|
    M: NDArray  # (K, 6, n + 1) d e / d [q_k, tau_k]
    g: NDArray  # (K, n + 1) gradient of c_k (smoothed norms)
    C: NDArray  # (K, n + 1, n + 1) Gauss-Newton curvature of c_k (PSD)


_EPS_P, _EPS_W = 1e-6, 1e-5  # smoothing of the norms' gradients at zero (m, rad)


def waypoint_terms(problem: PathProblem, Q: NDArray, tau: NDArray) -> Terms:
    """Each waypoint's error against ``T(tau_k)`` and its linearisation in ``[q_k, tau_k]``.

    The position Jacobian is the point Jacobian, the orientation one the inverse right Jacobian of
    SO(3) times ``J_w``; ``dT/dtau = T(tau) [xi]`` with the screw's constant body twist ``xi``.
    ``g`` and ``C`` are the gradient and the Gauss-Newton curvature of the smoothed norms of
    ``c_k = |e_p| + w |e_w|``.
    """
    K, n = Q.shape
    T, J = batch_kinematics(problem.robot, Q)
    Tt = problem.motion.at(tau)
    p, R = T[:, :3, 3], T[:, :3, :3]
    Rt = Tt[:, :3, :3]
    e = np.empty((K, 6))
    e[:, :3] = Tt[:, :3, 3] - p
    e[:, 3:] = rotation_vectors(Rt @ np.swapaxes(R, 1, 2))
    Jw = J[:, 3:]
    Jp = J[:, :3] - cross(p[:, None, :], np.swapaxes(Jw, 1, 2)).swapaxes(1, 2)
    xi = problem.motion.twist
    M = np.empty((K, 6, n + 1))
    M[:, :3, :n] = -Jp
    M[:, :3, n] = Rt @ xi[3:]
    Jl_inv = left_jacobian_inverse(e[:, 3:])
    M[:, 3:, :n] = -np.swapaxes(Jl_inv, 1, 2) @ Jw  # J_r^-1(phi) = J_l^-1(phi)^T
    M[:, 3:, n] = (Jl_inv @ (Rt @ xi[:3])[:, :, None])[:, :, 0]
    c = np.linalg.norm(e[:, :3], axis=1)
    w_r = problem.orientation_weight
    c += w_r * np.linalg.norm(e[:, 3:], axis=1)
    g = np.zeros((K, n + 1))
    C = np.zeros((K, n + 1, n + 1))
    for part, eps, w in ((slice(0, 3), _EPS_P, 1.0), (slice(3, 6), _EPS_W, w_r)):
        # |e + M d| ~ |e| + u.M d + 0.5 d' M' (I - u u') M d / |e|, u = e / |e|
        ep, Mp = e[:, part], M[:, part]
        rho = np.sqrt(np.sum(ep**2, axis=1) + eps**2)
        uM = np.einsum("ki,kij->kj", ep / rho[:, None], Mp)
        g += w * uM
        MM = np.einsum("kij,kil->kjl", Mp, Mp)
        C += (w / rho)[:, None, None] * (MM - uM[:, :, None] * uM[:, None, :])
    return Terms(e, c, M, g, C)
