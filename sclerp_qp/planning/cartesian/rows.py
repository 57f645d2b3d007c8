"""The rows between two waypoints' configurations: points of their ScLERP segment, each a row QP.

Two consecutive waypoints ``T_a``, ``T_b`` with configurations ``q_a``, ``q_b`` are joined by
``m - 1`` rows, ``m`` the fewest that keep every joint within :data:`ROW_SHARE` of its per-row
step on the joint-space line from ``q_a`` to ``q_b`` (none when the waypoints are a row apart).
Row ``k`` starts on that line, ``q_a + (k / m)(q_b - q_a)``, and the row QP on mink
(:class:`~sclerp_qp.ik.row_qp.RowQP`: FrameTask, limits, the obstacles' clearance rows) moves it
toward the segment's pose ``sclerp(T_a, T_b, k / m)`` inside a box of half the remaining share of
the step about the line. Rows therefore differ from their neighbours (and from ``q_b``) by at
most the per-row step, stay inside the limits exactly, and lie on the segment where the QP can
reach it; how far each is from its target is reported.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...geometry.screw import ScrewMotion
from ...geometry.se3 import pose_error
from ...ik.row_qp import RowQP

ROW_SHARE = 0.8
"""The share of a joint's per-row step the line between rows may use; the QP's box the rest."""

SOLVES = 3
"""Row QPs a row at most."""


class SegmentRows(NamedTuple):
    """The rows strictly between two waypoints.

    Attributes:
        q: (m - 1, n) the rows.
        position: (m - 1,) each row's distance from its target on the segment (m).
        orientation: (m - 1,) its angle from the target's orientation (rad).
    """

    q: NDArray
    position: NDArray
    orientation: NDArray


def segment_rows(
    row: RowQP,
    q_a: NDArray,
    q_b: NDArray,
    T_a: NDArray,
    T_b: NDArray,
    step: NDArray,
    lower: NDArray,
    upper: NDArray,
    tolerance: tuple[float, float],
) -> SegmentRows:
    """The rows between ``q_a`` (at ``T_a``) and ``q_b`` (at ``T_b``) (module docstring).

    Args:
        row: The row QP (with the obstacles' clearance rows, if any).
        q_a, q_b: The two waypoints' configurations.
        T_a, T_b: Their poses ``T_world_ee``.
        step: (n,) each joint's per-row step.
        lower, upper: The joint limits the rows keep.
        tolerance: A row within these position (m) and orientation (rad) errors of its target
            takes no more QPs.
    """
    n = len(q_a)
    m = int(np.ceil(np.max(np.abs(q_b - q_a) / (ROW_SHARE * step))))
    if m <= 1:
        return SegmentRows(np.zeros((0, n)), np.zeros(0), np.zeros(0))
    motion = ScrewMotion.between(T_a, T_b)
    half = 0.5 * (1.0 - ROW_SHARE) * step
    rows, dp, dw = [], [], []
    for k in range(1, m):
        line = q_a + (q_b - q_a) * (k / m)
        lo = np.maximum(lower, line - half)
        hi = np.minimum(upper, line + half)
        target = motion.at(k / m)
        q = np.clip(line, lo, hi)
        for _ in range(SOLVES):
            e = pose_error(row.robot.fk(q), target)
            if np.linalg.norm(e[:3]) <= tolerance[0] and np.linalg.norm(e[3:]) <= tolerance[1]:
                break
            dq = row.solve(q, target, lo - q, hi - q)
            if dq is None:
                break
            q = np.clip(q + dq, lo, hi)
        e = pose_error(row.robot.fk(q), target)
        rows.append(q)
        dp.append(float(np.linalg.norm(e[:3])))
        dw.append(float(np.linalg.norm(e[3:])))
    return SegmentRows(np.array(rows), np.array(dp), np.array(dw))
