"""The starting paths of the whole-path optimiser, each from ``q_start`` to a goal configuration.

Built on the tracker's rows (the blocked attempt forward, the screw tracked backward from each
goal configuration), joint lines, and the screw followed as a soft task beside a posture (as the
planner's ``blend`` repair does).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ...errors import InvalidInputError
from ...ik.weights import QpWeights
from ..joint_line import joint_line
from ..soft_screw import soft_screw_rows
from .finish import polish_goal
from .problem import PathProblem, TrackRows
from .tau import nearest_tau


def initial_paths(
    problem: PathProblem,
    q_start: NDArray,
    q_goals: Sequence[NDArray],
    partial_rows: Sequence[NDArray] | NDArray | None,
    track: TrackRows | None,
) -> list[NDArray]:
    """Starting paths for :func:`~.optimize.optimize_path`, each (N_i, n), ``q_start`` to a goal.

    1. The tracker's partial path (rows up to where the screw was blocked) continued by a joint
       line to the goal configuration nearest its last row;
    2. joint lines from ``q_start`` to each goal configuration (up to four), and for the first
       two, the screw followed as a soft task beside a posture on that line (a light and a
       heavy posture weight, as the planner's ``blend`` repair does);
    3. the screw tracked *backwards* from each goal configuration (``track(q_goal, T_goal,
       T_start)``, rows reversed), bridged from ``q_start`` by a joint line;
    4. the forward partial path and each backward one, joined where they come closest in joint
       space among the rows whose screw parameters overlap (or end to start if they do not).

    Args:
        problem: The path problem.
        q_start: The start configuration (n,).
        q_goals: Goal configurations inside the limits (e.g. from
            :func:`sclerp_qp.ik.multistart.goal_configurations`), nearest first is best.
        partial_rows: The tracker's rows from ``q_start``, or None.
        track: The tracker, or None to skip 3 and 4.

    Raises:
        InvalidInputError: If there is no goal configuration.
    """
    if len(q_goals) == 0:
        raise InvalidInputError("initial_paths needs at least one goal configuration")
    q_start = np.asarray(q_start, dtype=float)
    goals = [np.asarray(g, dtype=float) for g in q_goals[:4]]
    partial = (
        np.asarray(partial_rows, dtype=float) if partial_rows is not None else q_start[None]
    ).reshape(-1, q_start.size)
    if len(partial) == 0 or not np.array_equal(partial[0], q_start):
        partial = np.vstack([q_start, partial])
    step = problem.step
    nearest = min(goals, key=lambda g: float(np.max(np.abs(g - partial[-1]) / step)))
    paths = [np.vstack([partial, np.array(joint_line(partial[-1], nearest, step))[1:]])]
    paths += [np.array(joint_line(q_start, g, step)) for g in goals]
    paths += [_posture_path(problem, q_start, g, w) for g in goals[:2] for w in _POSTURE_WEIGHTS]
    if track is None:
        return paths
    T_start = problem.motion.at(0.0)
    tau_forward = nearest_tau(problem, partial)
    for g in goals:
        back = np.asarray(track(g, problem.T_goal, T_start), dtype=float).reshape(-1, g.size)
        if len(back) == 0:
            continue
        rev = back[::-1]
        paths.append(np.vstack([np.array(joint_line(q_start, rev[0], step)), rev[1:]]))
        if len(partial) > 1:
            paths.append(_meet(partial, tau_forward, rev, nearest_tau(problem, rev), step))
    return paths


_POSTURE_WEIGHTS = (0.01, 1.0)


def _posture_path(problem: PathProblem, q_start: NDArray, q_goal: NDArray, weight: float):
    """Rows that follow the screw as a soft task beside a posture on the joint line to ``q_goal``
    (:func:`~sclerp_qp.planning.soft_screw.soft_screw_rows`, as the ``blend`` repair).

    Rows that converge on ``T_goal`` end it (or, if they do not get there, a joint line to
    ``q_goal``). The rows converging on the goal get 3 QP solves each (10 cost twice the time
    and gave the same starts, measured).
    """
    step, motion = problem.step, problem.motion
    k = max(
        math.ceil(float(np.max(np.abs(q_goal - q_start) / step))),
        math.ceil(float(np.linalg.norm(motion.twist)) / 0.02),
        1,
    )
    weights = QpWeights(position=1.0, orientation=0.5, damping=1e-6, posture=weight)
    rows, _ = soft_screw_rows(
        problem.row, problem.robot.kinematics, motion, q_start, q_goal, problem.box, weights, k
    )
    path = polish_goal(problem, np.array(rows), max_rows=30, max_solves=3)
    if problem.reaches(path[-1]):
        return path
    return np.vstack([path, np.array(joint_line(path[-1], q_goal, step))[1:]])


def _meet(
    forward: NDArray, tau_f: NDArray, backward: NDArray, tau_b: NDArray, step: NDArray
) -> NDArray:
    """``forward[:i+1]``, a joint line, ``backward[j:]``; rows i, j nearest with tau_f >= tau_b."""
    dist = np.max(np.abs(forward[:, None] - backward[None]) / step, axis=2)
    overlap = tau_f[:, None] >= tau_b[None]
    if np.any(overlap):
        dist = np.where(overlap, dist, np.inf)
        i, j = np.unravel_index(int(np.argmin(dist)), dist.shape)
    else:
        i, j = len(forward) - 1, 0
    return np.vstack(
        [forward[: i + 1], np.array(joint_line(forward[i], backward[j], step))[1:-1], backward[j:]]
    )
