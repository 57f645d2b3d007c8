"""SO(3) helpers: the hat map, the rotation vector (the log of SO(3)) and the rotation angle."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray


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


def rotation_angle(R: NDArray) -> NDArray:
    """The rotation angle of each rotation matrix in ``R`` (..., 3, 3), in [0, pi].

    ``atan2(|vee(R - R^T)| / 2, (tr R - 1) / 2)``: accurate near 0 and near pi, where ``acos``
    of the trace alone loses half the digits. Not checked (a planner's inner loop calls it).
    """
    tr = np.trace(R, axis1=-2, axis2=-1)
    skew = np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
        axis=-1,
    )
    return np.arctan2(0.5 * np.linalg.norm(skew, axis=-1), 0.5 * (tr - 1.0))
