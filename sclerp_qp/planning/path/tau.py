"""Each row's screw parameter: the nearest tau of a row, and the monotone taus of a path.

A path's rows are compared with the screw ``T(tau)`` on a grid of taus by the combined distance
``|p(q_k) - p(tau)| + w angle(R(tau)^T R(q_k))`` (``w`` the problem's orientation weight), all
rows in one forward-kinematics batch.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ...geometry.so3 import pairwise_rotation_angles
from .problem import PathProblem


def distances(problem: PathProblem, rows: NDArray, samples: int) -> tuple[NDArray, NDArray]:
    """The combined distance of each row's pose to the screw at ``samples`` taus, (N, samples)."""
    taus, (d,) = distances_of(problem, [rows], samples)
    return taus, d


def distances_of(
    problem: PathProblem, paths: Sequence[NDArray], samples: int
) -> tuple[NDArray, list[NDArray]]:
    """:func:`distances` of several paths (N_i, n) at once: one FK batch, one pairwise pass.

    Each row's distances depend on that row alone, so the split results are those of one path
    at a time (the batch only saves the per-call overhead).
    """
    rows = np.concatenate(paths)
    poses = problem.poses(rows)
    taus = np.linspace(0.0, 1.0, samples)
    path = problem.motion.at(taus)
    d = np.linalg.norm(path[None, :, :3, 3] - poses[:, None, :3, 3], axis=2)
    d += problem.orientation_weight * pairwise_rotation_angles(poses[:, :3, :3], path[:, :3, :3])
    return taus, np.split(d, np.cumsum([len(r) for r in paths])[:-1])


def nearest_tau(problem: PathProblem, rows: NDArray, samples: int = 101) -> NDArray:
    """Each row's nearest screw parameter for the combined measure, on a grid (no refinement)."""
    taus, d = distances(problem, rows, samples)
    return taus[np.argmin(d, axis=1)]


def monotone_tau(problem: PathProblem, rows: NDArray, samples: int = 101) -> NDArray:
    """The non-decreasing taus of ``rows`` (the last at 1) with the least sum of squared distances.

    A dynamic programme over a tau grid: ``cost[k, g] = d[k, g]^2 + min_{g' <= g} cost[k-1, g']``.
    (The rows' own nearest taus, made monotone by a running maximum, can put every row after an
    early visit near the goal at the goal's end of the screw.)
    """
    return monotone_fit(*distances(problem, rows, samples))[0]


def monotone_fit(taus: NDArray, d: NDArray) -> tuple[NDArray, float]:
    """The DP of :func:`monotone_tau` on the distances ``d`` (K, G) at the grid ``taus`` (G,),
    and the largest distance of a row at its tau."""
    K, G = d.shape
    cost = d**2
    choice = np.zeros((K, G), dtype=int)
    index = np.arange(G)
    for k in range(1, K):
        prev = cost[k - 1]
        best = np.minimum.accumulate(prev)
        choice[k] = np.maximum.accumulate(np.where(prev == best, index, 0))
        cost[k] += best
    g = G - 1
    out = np.empty(K)
    worst = 0.0
    for k in range(K - 1, -1, -1):
        out[k] = taus[g]
        worst = max(worst, float(d[k, g]))
        g = choice[k, g]
    return out, worst
