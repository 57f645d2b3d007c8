"""SO(3) helpers: the hat map and the rotation vector (the log of SO(3))."""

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
