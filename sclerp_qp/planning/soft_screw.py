"""The screw as a soft task beside a posture on the joint line to a goal configuration.

Row ``i`` of ``k`` targets ``T(i/k)`` and the posture ``q_0 + (i/k)(q_goal - q_0)`` with the
weights' posture cost (both references arrive together, so the rows cannot stall); a light
posture stays near the screw, a heavy one near the joint line. The ``blend`` repair and the path
optimiser's posture starts are these rows.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ..geometry.screw import ScrewMotion
from ..ik.pose_loop import Kinematics, RowBox, RowSolver, Tolerance, converge
from ..ik.weights import QpWeights


def soft_screw_rows(
    row: RowSolver,
    kinematics: Kinematics,
    motion: ScrewMotion,
    q0: NDArray,
    q_goal: NDArray,
    box_of: Callable[[NDArray], RowBox],
    weights: QpWeights,
    k: int,
    settle: int = 0,
    tolerance: Tolerance | None = None,
) -> tuple[list[NDArray], int]:
    """Rows from ``q0`` (``rows[0]``) along the soft screw, and the row QP solves spent.

    Args:
        row: The row QP.
        kinematics: ``q -> (T_world_ee, J_s)``.
        motion: The screw ``T(tau)`` from ``T_world_ee(q0)`` to the goal.
        q0: The start configuration.
        q_goal: The goal configuration the posture line ends at.
        box_of: ``box_of(q)``: the box of the row after ``q``.
        weights: The row QP's weights (``posture`` the posture's cost).
        k: Rows along the screw.
        settle: Then up to this many rows at ``T_goal``, the posture a spring on the lag to
            ``q_goal``, until the pose is within ``tolerance``.
        tolerance: The settle rows' tolerance.
    """
    q, rows, solves = q0.copy(), [q0.copy()], 0
    targets = motion.at(np.arange(1, k + 1) / k)  # T(i/k), all at once
    for i in range(1, k + 1):
        box = box_of(q)
        posture = np.clip(q0 + (i / k) * (q_goal - q0) - q, box.lo - q, box.hi - q)
        dq = row.solve(q, targets[i - 1], box.lo - q, box.hi - q, posture, weights)
        solves += 1
        if dq is not None:
            q = np.clip(q + dq, box.lo, box.hi)
        rows.append(q.copy())
    if settle and tolerance is not None:
        more, spent, _ = converge(
            row,
            kinematics,
            q,
            motion.at(1.0),
            tolerance,
            box_of,
            settle,
            max_solves=1,
            posture=lambda x, _T, _J: q_goal - x,
            weights=weights,
        )
        rows += more
        solves += spent
    return rows, solves
