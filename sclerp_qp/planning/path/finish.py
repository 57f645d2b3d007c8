"""Finishing an optimised path: the goal polished, the steps densified, the extra rows verified.

Every figure of the finished path is recomputed by forward kinematics from its rows.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import NDArray

from ...ik.pose_loop import NEVER, converge, drive
from ...ik.weights import QpWeights
from ..evaluate import combined_deviations, screw_deviation
from ..joint_line import joint_line
from .problem import OptimizedPath, PathProblem, RowConstraints


def finish(
    problem: PathProblem, q_start: NDArray, rows: NDArray, candidate: int, q_goal: NDArray
) -> OptimizedPath | None:
    """Clip, polish the goal, densify, verify the extra rows; the combined deviation by FK.

    If the polish does not reach the goal, a joint line to ``q_goal`` (the candidate's own last
    row before optimisation) follows, when that configuration reaches it.
    """
    rows = np.clip(rows, problem.lower, problem.upper)
    rows[0] = q_start
    rows = polish_goal(problem, rows)
    if not problem.reaches(rows[-1]) and problem.reaches(q_goal):
        rows = np.vstack([rows, np.clip(q_goal, problem.lower, problem.upper)])
    rows = densify(rows, problem.step)
    rows = verify_rows(problem, rows)
    if rows is None:
        return None
    dev = combined_deviation(problem, rows, problem.orientation_weight)
    return OptimizedPath(rows, problem.reaches(rows[-1]), dev, math.nan, math.nan, candidate, 0)


def combined_deviation(problem: PathProblem, rows: NDArray, weight: float) -> float:
    """The largest combined deviation of ``rows`` from the screw (m-eq, by FK), orientation
    weighted by ``weight`` (m/rad)."""
    poses = problem.poses(rows)
    return float(combined_deviations(poses, problem.motion.at(0.0), problem.T_goal, weight).max())


def with_screw_deviation(problem: PathProblem, path: OptimizedPath) -> OptimizedPath:
    """``path`` with its position and orientation deviations (by FK), for the chosen one only."""
    poses = problem.poses(path.rows)
    dev_p, dev_r = screw_deviation(poses, problem.motion.at(0.0), problem.T_goal)
    return path._replace(deviation_position=dev_p, deviation_orientation=dev_r)


POLISH = QpWeights(position=1.0, orientation=0.5, damping=1e-8, posture=0.0)
"""The row QP's weights of the goal's polish (light damping: the last row is near the goal)."""


def polish_goal(
    problem: PathProblem, rows: NDArray, max_rows: int = 20, max_solves: int = 10
) -> NDArray:
    """Drive the last row onto ``T_goal`` (the final tolerance) within its step box.

    The pose loop (:func:`~sclerp_qp.ik.pose_loop.drive`, on the problem's row QP) moves the
    last row inside the limits and within the step of the row before it; if that does not reach,
    up to ``max_rows`` rows that converge on the goal are appended
    (:func:`~sclerp_qp.ik.pose_loop.converge`).
    """
    rows = rows.copy()
    tol, kinematics = problem.tolerance.final, problem.robot.kinematics
    if len(rows) > 1:  # rows[0] is q_start: it stays
        got = drive(
            problem.row,
            kinematics,
            rows[-1],
            problem.T_goal,
            tol,
            problem.box(rows[-2]),
            max_solves,
            stall=NEVER,
            weights=POLISH,
            origin=rows[-2],
        )
        rows[-1] = got.q
        if got.reached:
            return rows
    more, _, _ = converge(
        problem.row,
        kinematics,
        rows[-1],
        problem.T_goal,
        tol,
        problem.box,
        max_rows,
        max_solves,
        weights=POLISH,
        stall=NEVER,
    )
    return np.vstack([rows, *more]) if more else rows


def densify(rows: NDArray, step: NDArray) -> NDArray:
    """Insert joint-line rows wherever a step exceeds ``step`` (then every step is within it)."""
    out = [rows[:1]]
    for a, b in itertools.pairwise(rows):
        if np.all(np.abs(b - a) <= step):
            out.append(b[None])
        else:
            out.append(np.array(joint_line(a, b, step))[1:])
    return np.vstack(out)


def verify_rows(problem: PathProblem, rows: NDArray, depth: int = 4) -> NDArray | None:
    """Check ``G (q_k - q_{k-1}) <= h`` on every step exactly; subdivide a violating step.

    Returns the rows (perhaps with inserted ones), or None if a step still violates its rows
    after ``depth`` halvings.
    """
    fn = problem.row_constraints
    if fn is None:
        return rows
    out = [rows[:1]]
    for a, b in itertools.pairwise(rows):
        piece = _honour(fn, a, b, depth)
        if piece is None:
            return None
        out.append(piece)
    return np.vstack(out)


def _honour(fn: RowConstraints, a: NDArray, b: NDArray, depth: int) -> NDArray | None:
    got = fn(a, b - a)
    if got is None or len(got[1]) == 0:
        return b[None]
    G, h = np.atleast_2d(np.asarray(got[0], float)), np.asarray(got[1], float)
    if np.all(G @ (b - a) <= h + 1e-12):
        return b[None]
    if depth == 0:
        return None
    mid = 0.5 * (a + b)
    first = _honour(fn, a, mid, depth - 1)
    second = None if first is None else _honour(fn, mid, b, depth - 1)
    return None if second is None else np.vstack([first, second])
