"""The geometric path a trajectory follows: the rows' polyline with its corners rounded.

A planned path is a polyline of joint rows. TOPP-RA needs a path ``q(s)`` that is C¹ with a
bounded second derivative; a cubic spline through the rows would do that but overshoots between
them (and can leave the joint limits). :class:`BlendedPath` instead

1. simplifies the rows (Ramer–Douglas–Peucker: drop rows within ``simplify`` of the chord),
2. replaces each corner ``W_i`` of the simplified polyline by a quadratic blend from
   ``W_i − ℓ u_{i−1}`` to ``W_i + ℓ u_i`` (u the unit segment directions), the Bézier curve with
   control points ``W_i − ℓ u_{i−1}, W_i, W_i + ℓ u_i``.

The path parameter ``s`` is the polyline's arc length; each piece is ``q(s) = a + b σ + c σ²``,
``σ = s − s_start``: a line has ``b = u, c = 0``; a blend has ``b = u_{i−1}``,
``c = (u_i − u_{i−1}) / (4ℓ)`` over ``σ ∈ [0, 2ℓ]``, so ``q'`` is continuous and
``q'' = (u_i − u_{i−1}) / (2ℓ)`` is constant on the blend. A blend lies in the triangle of its
control points — inside the joint limits whenever the rows are — and strays at most
``ℓ sin(θ/2) / 2`` from the corner (θ the turning angle), so ``ℓ = min(2 δ / sin(θ/2), half of
either segment)`` keeps it within ``δ = blend`` of the polyline.
"""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import toppra
from numpy.typing import NDArray

_TINY = 1e-12

MIN_GAP = 1e-8
"""Smallest toppra grid interval, relative to the path's length."""


def simplify(rows: NDArray[np.float64], tolerance: float) -> NDArray[np.intp]:
    """Indices of the rows that Ramer–Douglas–Peucker keeps (first and last always).

    Every dropped row lies within ``tolerance`` of the segment between the kept rows around it.
    """
    keep = np.zeros(len(rows), dtype=bool)
    keep[[0, -1]] = True
    stack = [(0, len(rows) - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        d = segment_distance(rows[i + 1 : j], rows[i], rows[j])
        k = int(np.argmax(d))
        if d[k] > tolerance:
            k += i + 1
            keep[k] = True
            stack += [(i, k), (k, j)]
    return np.flatnonzero(keep)


def segment_distance(points: NDArray, a: NDArray, b: NDArray) -> NDArray[np.float64]:
    """Euclidean distance of each of ``points`` (m, n) from the segment ``[a, b]``."""
    ab = b - a
    denom = float(ab @ ab)
    lam = np.zeros(len(points)) if denom < _TINY**2 else np.clip((points - a) @ ab / denom, 0, 1)
    return np.linalg.norm(points - (a + lam[:, None] * ab), axis=1)


def polyline_distance(points: NDArray, rows: NDArray) -> NDArray[np.float64]:
    """Euclidean distance of each of ``points`` (m, n) from the polyline through ``rows``."""
    points = np.atleast_2d(points)
    if len(rows) == 1:
        return np.linalg.norm(points - rows[0], axis=1)
    best = np.full(len(points), np.inf)
    for a, b in pairwise(rows):
        best = np.minimum(best, segment_distance(points, a, b))
    return best


class BlendedPath(toppra.interpolator.AbstractGeometricPath):
    """A polyline through waypoints with quadratic corner blends, as a toppra geometric path.

    Attributes:
        waypoints_: (M, n) the polyline's vertices (no two equal).
        starts: (K,) path parameter where each piece starts; ``length`` the total.
        coeffs: (K, 3, n) the ``a, b, c`` of each piece.
    """

    def __init__(self, waypoints: NDArray[np.float64], blend: float) -> None:
        """Blend the corners of the polyline through ``waypoints`` within ``blend`` of it."""
        W = np.asarray(waypoints, dtype=float)
        seg = np.diff(W, axis=0)
        lengths = np.linalg.norm(seg, axis=1)
        u = seg / lengths[:, None]
        half = np.zeros(len(W))  # ℓ at each vertex
        for i in range(1, len(W) - 1):
            sin_half = math.sqrt(max(0.0, 1.0 - float(u[i - 1] @ u[i])) / 2.0)
            if sin_half > 1e-9:
                half[i] = min(2.0 * blend / sin_half, lengths[i - 1] / 2, lengths[i] / 2)
        self.vertex_s = np.concatenate([[0.0], np.cumsum(lengths)])
        starts, coeffs = [], []
        for i in range(len(W) - 1):
            line = lengths[i] - half[i] - half[i + 1]
            if line > _TINY or half[i] == half[i + 1] == 0.0:  # a lone segment of any length
                starts.append(self.vertex_s[i] + half[i])
                coeffs.append((W[i] + half[i] * u[i], u[i], np.zeros_like(u[i])))
            if half[i + 1] > 0.0:
                ell = half[i + 1]
                starts.append(self.vertex_s[i + 1] - ell)
                coeffs.append((W[i + 1] - ell * u[i], u[i], (u[i + 1] - u[i]) / (4 * ell)))
        self.waypoints_ = W
        self.starts = np.array(starts)
        self.coeffs = np.array(coeffs)
        self.length = float(self.vertex_s[-1])
        self._n = W.shape[1]

    @property
    def dof(self) -> int:
        return self._n

    @property
    def path_interval(self) -> NDArray[np.float64]:
        return np.array([0.0, self.length])

    @property
    def boundaries(self) -> NDArray[np.float64]:
        """Where the pieces start, and the end: the points where ``q''`` may jump."""
        return np.append(self.starts, self.length)

    def piece(self, s: NDArray) -> NDArray[np.intp]:
        """Index of the piece holding each ``s`` (the later piece at a boundary)."""
        k = np.searchsorted(self.starts, s, side="right") - 1
        return np.clip(k, 0, len(self.starts) - 1)

    def evaluate(self, s: NDArray, k: NDArray[np.intp], order: int) -> NDArray[np.float64]:
        """``q``, ``q'`` or ``q''`` (order 0, 1, 2) at ``s`` on the given pieces, (m, n)."""
        a, b, c = self.coeffs[k, 0], self.coeffs[k, 1], self.coeffs[k, 2]
        sigma = (s - self.starts[k])[:, None]
        if order == 0:
            return a + sigma * (b + sigma * c)
        if order == 1:
            return b + 2.0 * sigma * c
        return 2.0 * c

    def __call__(self, path_positions, order: int = 0) -> NDArray[np.float64]:
        s = np.atleast_1d(np.asarray(path_positions, dtype=float))
        out = self.evaluate(s, self.piece(s), order)
        return out[0] if np.ndim(path_positions) == 0 else out

    def project(self, rows: NDArray[np.float64], owner: NDArray[np.intp]) -> NDArray[np.float64]:
        """The path parameter of each row: its projection onto its polyline segment.

        Args:
            rows: (m, n) rows of the original path.
            owner: The index of the simplified segment each row belongs to.
        """
        W = self.waypoints_
        a, b = W[owner], W[owner + 1]
        ab = b - a
        lam = np.clip(np.einsum("ij,ij->i", rows - a, ab) / np.einsum("ij,ij->i", ab, ab), 0, 1)
        s = self.vertex_s[owner] + lam * (self.vertex_s[owner + 1] - self.vertex_s[owner])
        return np.maximum.accumulate(s)

    def gridpoints(self, intervals: int) -> NDArray[np.float64]:
        """A toppra grid: every piece boundary, each piece cut into intervals of at most
        ``length / intervals``, and a short interval just before each interior boundary.

        On a piece, ``q'`` is linear and ``q''`` constant, so with a constant path acceleration
        the joint acceleration is linear in ``s`` between gridpoints of one piece and toppra's
        constraints at the gridpoints hold everywhere. The short interval carries the left
        piece's ``q''`` up to (almost) the boundary, where toppra evaluates the right one's.
        A point closer than :data:`MIN_GAP` (relative to the length) to the one before it is
        left out: a sliver of a piece (a line between two blends that nearly meet) would give
        toppra an interval too short to be well conditioned. Such an interval belongs to the
        piece at its right end (:meth:`interval_pieces`).
        """
        bounds = self.boundaries
        h = self.length / max(intervals, 1)
        grid = []
        for lo, hi in pairwise(bounds):
            m = max(1, math.ceil((hi - lo) / h))
            grid.append(np.linspace(lo, hi, m + 1)[:-1])
            if hi < self.length:
                eps = min(1e-3 * (hi - lo), 1e-6 * self.length)
                if hi - eps > grid[-1][-1]:
                    grid.append([hi - eps])
        points = np.concatenate(grid)
        keep = [0.0]
        gap = MIN_GAP * self.length
        for s in points[1:-1]:
            if s - keep[-1] >= gap:
                keep.append(float(s))
        if self.length - keep[-1] < gap and len(keep) > 1:
            keep.pop()
        return np.array([*keep, self.length])

    def interval_pieces(self, grid: NDArray[np.float64]) -> NDArray[np.intp]:
        """The piece each grid interval lies on: the one at its right end (from the left)."""
        h = np.diff(grid)
        return self.piece(grid[1:] - 1e-9 * h)
