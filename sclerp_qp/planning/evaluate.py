"""How good a joint path is, recomputed from its rows by forward kinematics.

The same measures serve every planner (``pinv``, ``qp``, and the stock mink loop the benchmark
runs), so that they are compared on equal terms and no figure is a planner's own claim.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..geometry.screw import ScrewMotion
from ..geometry.se3 import ORIENTATION_WEIGHT
from ..geometry.so3 import pairwise_rotation_angles, rotation_angle
from ..robot.kinematic import Kinematic
from .result import LimitViolation

_SAMPLES = 257
_REFINE = 9
_GRID = 7
_CHUNK = 256


@dataclass(frozen=True)
class PathMetrics:
    """Figures of a joint path against its screw path and the joint limits.

    Attributes:
        poses: (N, 4, 4) end-effector poses of the rows.
        final_position_error: |p_last - p_goal| (m).
        final_orientation_error: Angle of R_last^T R_goal (rad).
        max_limit_violation: Largest excursion of any row outside the limits (rad or m).
        violations: One entry per joint that leaves its limits.
        max_deviation_position: Largest distance of a row's position from the screw path (m).
        max_deviation_orientation: Largest angle of a row's orientation from the screw path (rad).
        max_joint_step: Largest change of a joint between consecutive rows (rad or m).
    """

    poses: NDArray
    final_position_error: float
    final_orientation_error: float
    max_limit_violation: float
    violations: tuple[LimitViolation, ...]
    max_deviation_position: float
    max_deviation_orientation: float
    max_joint_step: float

    def reached(self, position_tolerance: float, orientation_tolerance: float) -> bool:
        """True if the last row is within both tolerances of the goal."""
        return (
            self.final_position_error <= position_tolerance
            and self.final_orientation_error <= orientation_tolerance
        )


def limit_violations(
    q: NDArray, lower: NDArray, upper: NDArray, names: tuple[str, ...]
) -> tuple[LimitViolation, ...]:
    """Every joint of the path ``q`` (N, n) that leaves ``[lower, upper]``, with its worst row."""
    excess = np.maximum(lower - q, 0.0) + np.maximum(q - upper, 0.0)
    out = []
    for j in np.flatnonzero(excess.max(axis=0) > 0.0):
        rows = np.flatnonzero(excess[:, j] > 0.0)
        worst = int(np.argmax(excess[:, j]))
        bound = lower[j] if q[worst, j] < lower[j] else upper[j]
        out.append(LimitViolation(names[j], int(rows[0]), worst, float(q[worst, j]), float(bound)))
    return tuple(out)


def screw_deviation(poses: NDArray, T_start: NDArray, T_goal: NDArray) -> tuple[float, float]:
    """Largest distance of ``poses`` from the screw path ``sclerp(T_start, T_goal, tau)``.

    For each pose the nearest point of the path (over tau in [0, 1]) is found separately for the
    position (m) and the orientation (rad): dense samples, then nested grids in the bracket
    around the best sample.

    Returns:
        ``(max position deviation, max orientation deviation)``.
    """
    if len(poses) > _CHUNK:  # the samples are (rows x 257 x 3 x 3): bound the memory
        parts = [
            screw_deviation(poses[i : i + _CHUNK], T_start, T_goal)
            for i in range(0, len(poses), _CHUNK)
        ]
        return max(p for p, _ in parts), max(r for _, r in parts)
    motion = ScrewMotion.between(T_start, T_goal)
    taus = np.linspace(0.0, 1.0, _SAMPLES)
    path = motion.at(taus)
    p, R = poses[:, :3, 3], poses[:, :3, :3]

    n = len(poses)

    def dist(tau: NDArray) -> NDArray:
        # One batch: the first n taus refine the position, the last n the orientation.
        Tt = motion.at(tau)
        d_p = np.linalg.norm(Tt[:, :n, :3, 3] - p, axis=-1)
        d_r = rotation_angle(np.swapaxes(Tt[:, n:, :3, :3], -1, -2) @ R)
        return np.concatenate([d_p, d_r], axis=1)

    d_pos = np.linalg.norm(path[None, :, :3, 3] - p[:, None], axis=2)
    d_rot = pairwise_rotation_angles(R, path[:, :3, :3])
    nearest = _refine_each(dist, np.concatenate([d_pos, d_rot]), taus)
    return float(nearest[:n].max(initial=0.0)), float(nearest[n:].max(initial=0.0))


def combined_screw_deviation(
    poses: NDArray,
    T_start: NDArray,
    T_goal: NDArray,
    orientation_weight: float = ORIENTATION_WEIGHT,
) -> float:
    """Largest combined distance of ``poses`` from the screw path ``sclerp(T_start, T_goal, tau)``.

    A pose's combined distance to the path point ``T(tau)`` is ``|p - p(tau)| + w·angle(R(tau)ᵀR)``
    (m, with ``w = orientation_weight`` in m/rad), minimised over ``tau`` in [0, 1] jointly, so
    position and orientation are measured at the *same* nearest path point. Neither separate
    measure of :func:`screw_deviation` (position, or ``w`` times orientation) exceeds it.

    Returns:
        The largest over the poses of that minimum (m-equivalent), 0.0 for no poses.
    """
    return float(combined_deviations(poses, T_start, T_goal, orientation_weight).max(initial=0.0))


def combined_deviations(
    poses: NDArray,
    T_start: NDArray,
    T_goal: NDArray,
    orientation_weight: float = ORIENTATION_WEIGHT,
) -> NDArray:
    """Each pose's combined distance (see :func:`combined_screw_deviation`) to the screw path, (N,).

    Dense samples of ``tau``, then nested grids in the bracket around the best.
    """
    motion = ScrewMotion.between(T_start, T_goal)
    taus = np.linspace(0.0, 1.0, _SAMPLES)
    path = motion.at(taus)
    p, R = poses[:, :3, 3], poses[:, :3, :3]

    def dist(tau: NDArray) -> NDArray:
        Tt = motion.at(tau)
        d_rot = rotation_angle(np.swapaxes(Tt[..., :3, :3], -1, -2) @ R)
        return np.linalg.norm(Tt[..., :3, 3] - p, axis=-1) + orientation_weight * d_rot

    d_pos = np.linalg.norm(path[None, :, :3, 3] - p[:, None], axis=2)
    d_rot = pairwise_rotation_angles(R, path[:, :3, :3])
    return _refine_each(dist, d_pos + orientation_weight * d_rot, taus)


def _refine_each(dist, sampled: NDArray, taus: NDArray) -> NDArray:
    """Each row's minimum of ``dist`` near its best sample, by nested grids; (m,).

    ``dist(tau)`` maps taus (P, m), column i belonging to row i, to distances (P, m). Each round
    evaluates ``_GRID`` interior points of every row's bracket at once and keeps the two grid
    cells around the best, shrinking the bracket ``(_GRID + 1) / 2`` times; the best value seen
    (never above the best sample) is returned.
    """
    k = np.argmin(sampled, axis=1)
    best = sampled.min(axis=1)
    a = taus[np.maximum(k - 1, 0)]
    b = taus[np.minimum(k + 1, len(taus) - 1)]
    fractions = np.arange(1, _GRID + 1)[:, None] / (_GRID + 1)
    for _ in range(_REFINE):
        h = (b - a) / (_GRID + 1)
        x = a + fractions * (b - a)  # (_GRID, m)
        f = dist(x)
        j = np.argmin(f, axis=0)
        best = np.minimum(best, f[j, np.arange(f.shape[1])])
        centre = x[j, np.arange(f.shape[1])]
        a, b = np.maximum(centre - h, a), np.minimum(centre + h, b)
    return best


def evaluate_path(robot: Kinematic, q: NDArray, T_start: NDArray, T_goal: NDArray) -> PathMetrics:
    """Recompute every figure of the path ``q`` (N, n) by forward kinematics."""
    poses = np.stack([robot.kinematics(row)[0] for row in q])
    last = poses[-1]
    violations = limit_violations(q, robot.lower, robot.upper, robot.names)
    dev_p, dev_r = screw_deviation(poses, T_start, T_goal)
    return PathMetrics(
        poses=poses,
        final_position_error=float(np.linalg.norm(last[:3, 3] - T_goal[:3, 3])),
        final_orientation_error=float(rotation_angle(last[:3, :3].T @ T_goal[:3, :3])),
        max_limit_violation=max((v.amount for v in violations), default=0.0),
        violations=violations,
        max_deviation_position=dev_p,
        max_deviation_orientation=dev_r,
        max_joint_step=float(np.abs(np.diff(q, axis=0)).max(initial=0.0)),
    )
