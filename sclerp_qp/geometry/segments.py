"""Distances between segments, and from segments to boxes, for stacks of them at once.

A capsule is a segment with a radius and a sphere a segment of length 0, so the distance of two
such geoms is ``|segment_a - segment_b| - r_a - r_b`` and of a capsule to a box
``|segment - box| - r``. Everything is vectorised over a leading axis (one problem a row), for
the batched clearance check of many configurations (:mod:`sclerp_qp.planning.cartesian`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

_EPS = 1e-18


def segment_distances(p0: NDArray, p1: NDArray, q0: NDArray, q1: NDArray) -> NDArray:
    """``min |p(s) - q(t)|`` over ``s, t`` in [0, 1], ``p(s) = p0 + s (p1 - p0)``, per row
    (:func:`closest_segment_points`' distance)."""
    return closest_segment_points(p0, p1, q0, q1)[0]


def closest_segment_points(
    p0: NDArray, p1: NDArray, q0: NDArray, q1: NDArray
) -> tuple[NDArray, NDArray, NDArray]:
    """``(distance, s, t)``: the least ``|p(s) - q(t)|`` over ``s, t`` in [0, 1], per row, and
    where (``p(s) = p0 + s (p1 - p0)``, ``q(t) = q0 + t (q1 - q0)``).

    The closest points of two segments (Ericson, *Real-Time Collision Detection*, 5.1.9): the
    unconstrained minimiser, clamped to the square and re-solved on the clamped edge. Segments of
    length 0 (points) are handled.

    Args:
        p0, p1: (..., 3) ends of the first segments.
        q0, q1: (..., 3) ends of the second segments.

    Returns:
        (...,) the distances (m) and the parameters ``s``, ``t`` of the closest points.
    """
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.einsum("...i,...i->...", d1, d1)
    e = np.einsum("...i,...i->...", d2, d2)
    b = np.einsum("...i,...i->...", d1, d2)
    c = np.einsum("...i,...i->...", d1, r)
    f = np.einsum("...i,...i->...", d2, r)
    a_ok, e_ok = a > _EPS, e > _EPS
    a_safe, e_safe = np.where(a_ok, a, 1.0), np.where(e_ok, e, 1.0)
    denom = a * e - b * b
    s = np.where(
        denom > _EPS * np.maximum(a * e, _EPS),
        (b * f - c * e) / np.where(denom > 0.0, denom, 1.0),
        0.0,
    )
    s = np.clip(s, 0.0, 1.0)
    t = np.where(e_ok, (b * s + f) / e_safe, 0.0)
    below, above = t < 0.0, t > 1.0
    t = np.clip(t, 0.0, 1.0)
    s = np.where(below, np.clip(-c / a_safe, 0.0, 1.0), s)
    s = np.where(above, np.clip((b - c) / a_safe, 0.0, 1.0), s)
    # degenerate segments: a point against a segment (or a point)
    s = np.where(a_ok, s, 0.0)
    t = np.where(a_ok, t, np.where(e_ok, np.clip(f / e_safe, 0.0, 1.0), 0.0))
    s = np.where(~e_ok & a_ok, np.clip(-c / a_safe, 0.0, 1.0), s)
    gap = r + s[..., None] * d1 - t[..., None] * d2
    return np.sqrt(np.einsum("...i,...i->...", gap, gap)), s, t


def point_box_distances(x: NDArray, half: NDArray) -> NDArray:
    """Distance from points ``x`` (..., 3) to the boxes ``|x_k| <= half_k`` about the origin
    (0 inside)."""
    out = np.maximum(np.abs(x) - half, 0.0)
    return np.sqrt(np.einsum("...i,...i->...", out, out))


def segment_box_distances(p0: NDArray, p1: NDArray, half: NDArray) -> NDArray:
    """``min |p(s) - box|`` over ``s`` in [0, 1] for boxes ``|x_k| <= half_k`` about the origin
    (:func:`closest_segment_box_points`' distance)."""
    return closest_segment_box_points(p0, p1, half)[0]


def closest_segment_box_points(p0: NDArray, p1: NDArray, half: NDArray) -> tuple[NDArray, NDArray]:
    """``(distance, s)``: ``min |p(s) - box|`` over ``s`` in [0, 1] for boxes ``|x_k| <= half_k``
    about the origin, and where (the box's closest point is ``p(s)`` clipped to the box).

    The squared distance from ``p(s)`` to a box is convex and piecewise quadratic in ``s``; its
    pieces end where a coordinate crosses a face plane (``p_k(s) = ±half_k``, at most six
    breakpoints). On each piece the active faces are fixed, the quadratic's minimiser is clamped
    to the piece, and the least value over the pieces is the exact minimum (0 where the segment
    enters the box). Express the segment in the box frame first.

    Args:
        p0, p1: (M, 3) segment ends in the box frame.
        half: (M, 3) (or (3,)) the boxes' half sizes.

    Returns:
        (M,) distances (m) and (M,) the parameters ``s`` of the closest points.
    """
    half = np.broadcast_to(half, p0.shape)
    d = p1 - p0
    moving = np.abs(d) > 1e-15
    d_safe = np.where(moving, d, 1.0)
    cuts = np.concatenate([(half - p0) / d_safe, (-half - p0) / d_safe], axis=-1)
    cuts = np.where(np.concatenate([moving, moving], axis=-1), cuts, 0.0)
    ends = np.zeros((len(p0), 2))
    ends[:, 1] = 1.0
    T = np.sort(np.concatenate([ends, np.clip(cuts, 0.0, 1.0)], axis=1), axis=1)  # (M, 8)
    lo, hi = T[:, :-1], T[:, 1:]
    mid = 0.5 * (lo + hi)
    x_mid = p0[:, None, :] + mid[..., None] * d[:, None, :]  # (M, 7, 3)
    bound = np.where(
        x_mid > half[:, None],
        half[:, None],
        np.where(x_mid < -half[:, None], -half[:, None], np.nan),
    )
    active = ~np.isnan(bound)
    dk = np.where(active, d[:, None, :], 0.0)
    A = np.einsum("mjk,mjk->mj", dk, dk)
    B = np.einsum("mjk,mjk->mj", dk, np.where(active, p0[:, None, :] - bound, 0.0))
    s = np.where(A > 0.0, -B / np.where(A > 0.0, A, 1.0), lo)
    s = np.clip(s, lo, hi)
    x = p0[:, None, :] + s[..., None] * d[:, None, :]
    dist = point_box_distances(x, half[:, None])
    best = dist.argmin(axis=1)
    rows = np.arange(len(p0))
    return dist[rows, best], s[rows, best]
