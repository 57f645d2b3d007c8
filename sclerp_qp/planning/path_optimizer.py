"""Whole-path optimisation: the joint path whose every row stays nearest the screw, all at once.

The row-by-row tracker commits to one row at a time; where the joint limits block the screw, the
repairs it falls back on leave the screw far more than they must. This module optimises all rows
of a path together. With rows ``q_0 = q_start`` (fixed), ``q_1 .. q_K`` and one free, monotone
screw parameter per row ``0 <= tau_1 <= ... <= tau_K = 1``, it solves

.. math::

    \\min_{q, \\tau} \\max_k \\; c_k + \\text{small mean, smoothness and goal terms}, \\qquad
    c_k = |p_k(q_k) - p(\\tau_k)| + w \\, \\angle(R(\\tau_k)^T R_k(q_k))

subject to ``lower <= q_k <= upper`` and ``|q_k - q_{k-1}| <= step`` (per joint) on every row, and
optionally ``G (q_k - q_{k-1}) <= h`` with ``(G, h) = row_constraints(q_{k-1})`` (obstacle
clearance rows, user limits). ``w = 0.1 m/rad`` keeps orientation in the objective: minimising
position alone trades it away. The last row is pulled to ``T_goal`` by a stiff penalty (its
``tau`` is fixed at 1), so the goal configuration may slide along its self-motion; a final polish
then drives it within the tolerances (see :func:`optimize_path`).

Each iteration is one Gauss-Newton QP of the whole path (a sequential QP): the pose error
``e_k = [p(tau_k) - p_k; log(R(tau_k) R_k^T)]`` (world frame) is linearised in ``q_k`` (the point
Jacobian and the inverse right Jacobian of SO(3)) and in ``tau_k`` (``dT/dtau = T(tau) [xi]`` with
the screw's constant body twist ``xi``); the largest ``c_k`` becomes an epigraph variable ``t`` with
one linearised row per waypoint, and the rows' norm curvature weighted by the epigraph rows'
multipliers of the previous QP (the Lagrangian's Hessian of the minimax) enters the objective; a
trust region on ``q`` and ``tau`` keeps the model honest (the step is accepted by the ratio of
actual to predicted decrease of the merit, recomputed by FK). The QP is sparse and banded (one
``(n+1)``-block a waypoint, coupled to its neighbours by the step and smoothness rows). Its
backend (``OptimizerOptions.solver``, one class a solver) is set up once per candidate and its
data updated in place (a retry with a smaller trust region changes only the bounds). PIQP, a
sparse proximal interior-point method (a declared dependency), is the default: it solves each QP
to ~1e-8 of the optimum in ~13 iterations (multistage KKT factorisation of the banded system),
in about the time OSQP takes to stop at its 100-iteration cap, which it reaches on most of these
QPs with a step ~1e-3 m-eq off the optimum (measured on the Panda's and UR5e's QPs: 5-8 ms a QP
of 100 waypoints for either). OSQP is the fallback: for a QP PIQP finds infeasible (OSQP's
iterate at the cap is then the step), and for the rest of a candidate once PIQP fails otherwise
or is not installed. The ratio test judges every step, so an inexact QP solution costs a retry,
not a wrong path.

Several initial paths (:func:`initial_paths`) are ranked by their largest error before any QP
(forward kinematics only); the best are screened by a few SQP iterations at a quarter of the
waypoints (and four times the step bound), and the best of those refined at full resolution,
warm-started from the screened path's trust region and epigraph multipliers. A candidate's SQP
stops as soon as it stalls. The QP's index layout is built once per K and its sparsity pattern
sorted once per candidate.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidInputError
from ..geometry.screw import ScrewMotion
from ..geometry.se3 import ORIENTATION_WEIGHT, point_jacobian, pose_error
from ..geometry.so3 import (
    cross,
    left_jacobian_inverse,
    pairwise_rotation_angles,
    rotation_vectors,
)
from ..ik.qp import QpWeights, qp_step
from ..robot.kinematic import Kinematic
from ..robot.poe import batch_kinematics
from .evaluate import combined_deviations, screw_deviation
from .optimizer_options import SOLVERS, OptimizerOptions  # noqa: F401  (SOLVERS: re-exported)
from .tracker import joint_line

RowConstraints = Callable[[NDArray], "tuple[NDArray, NDArray] | None"]
"""``row_constraints(q) -> (G, h) | None``: rows ``G dq <= h`` on the displacement from ``q``."""

Track = Callable[[NDArray, NDArray, NDArray], Sequence[NDArray]]
"""``track(q0, T_from, T_to) -> rows``: follow ``sclerp(T_from, T_to, tau)`` from ``q0``; the rows
(``rows[0] = q0``) end where the screw is blocked, or at ``T_to``."""


class PathProblem(NamedTuple):
    """What a path must do: follow ``motion`` to ``T_goal`` inside the bounds.

    Attributes:
        robot: The robot; ``robot.kinematics(q) -> (T_world_ee, J_s)``.
        motion: The screw motion from ``T_world_ee(q_start)`` to ``T_goal``.
        T_goal: The goal pose ``T_world_ee`` (4x4, base frame, metres).
        lower: Joint lower limits every row keeps (n,), e.g. a hair inside the robot's.
        upper: Joint upper limits (n,).
        step: The most joint i may move between two rows (n,), > 0.
        position_tolerance: The last row reaches the goal within this (m).
        orientation_tolerance: And within this (rad).
        row_constraints: Extra rows ``G dq <= h`` on each row's displacement from the row before,
            evaluated there, or None.
        orientation_weight: ``w`` of the optimised error ``c_k`` (m/rad): the reported measure's
            0.1 by default; :func:`tighten_position` lowers it.
    """

    robot: Kinematic
    motion: ScrewMotion
    T_goal: NDArray
    lower: NDArray
    upper: NDArray
    step: NDArray
    position_tolerance: float = 1e-4
    orientation_tolerance: float = 1e-3
    row_constraints: RowConstraints | None = None
    orientation_weight: float = ORIENTATION_WEIGHT


def path_problem(
    robot: Kinematic,
    q_start: ArrayLike,
    T_goal: ArrayLike,
    max_step: float = 0.1,
    position_tolerance: float = 1e-4,
    orientation_tolerance: float = 1e-3,
    row_constraints: RowConstraints | None = None,
) -> PathProblem:
    """The problem of the planner's bounds: limits ``1e-9 * range`` inside, ``step`` by speed.

    Joint i moves at most ``max_step * v_i / max(v)`` a row, ``v = robot.velocity_limits``.

    Raises:
        InvalidInputError: If ``max_step`` or a tolerance is not a positive number.
    """
    for name, value in (
        ("max_step", max_step),
        ("position_tolerance", position_tolerance),
        ("orientation_tolerance", orientation_tolerance),
    ):
        if not (np.isfinite(value) and value > 0.0):
            raise InvalidInputError(f"{name} must be a positive number, got {value!r}")
    q0 = robot.check_q(q_start, "q_start")
    T_goal = np.asarray(T_goal, dtype=float)
    motion = ScrewMotion.between(robot.kinematics(q0)[0], T_goal)
    v = np.asarray(robot.velocity_limits, dtype=float)
    margin = 1e-9 * (robot.upper - robot.lower)
    return PathProblem(
        robot,
        motion,
        T_goal,
        robot.lower + margin,
        robot.upper - margin,
        max_step * v / v.max(),
        position_tolerance,
        orientation_tolerance,
        row_constraints,
    )


class OptimizedPath(NamedTuple):
    """An optimised path, every figure recomputed by forward kinematics from its rows.

    Attributes:
        rows: (N, n) joint path; ``rows[0]`` is ``q_start``; every row inside the limits and every
            step within the bound exactly, and the extra rows (if any) verified on every step.
        reached: The last row is within both tolerances of ``T_goal``.
        deviation: The largest combined deviation of a row from the screw path, position plus
            ``orientation_weight`` (the problem's; 0.1 m/rad unless lowered) times orientation at
            the jointly nearest path point (m-equivalent).
        deviation_position: The largest distance of a row's position from the screw path (m).
        deviation_orientation: The largest angle of a row's orientation from the path (rad).
        candidate: The index of the initial path it was optimised from.
        qp_solves: QP solves spent over all candidates.
    """

    rows: NDArray
    reached: bool
    deviation: float
    deviation_position: float
    deviation_orientation: float
    candidate: int
    qp_solves: int


# --- initial paths ----------------------------------------------------------------------------


def initial_paths(
    problem: PathProblem,
    q_start: NDArray,
    q_goals: Sequence[NDArray],
    partial_rows: Sequence[NDArray] | NDArray | None,
    track: Track | None,
) -> list[NDArray]:
    """Starting paths for :func:`optimize_path`, each (N_i, n) from ``q_start`` to a goal config.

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
    paths = [np.vstack([partial, _joint_line(partial[-1], nearest, step)[1:]])]
    paths += [_joint_line(q_start, g, step) for g in goals]
    paths += [_posture_path(problem, q_start, g, w) for g in goals[:2] for w in _POSTURE_WEIGHTS]
    if track is None:
        return paths
    T_start = problem.motion.at(0.0)
    tau_forward = _nearest_tau(problem, partial)
    for g in goals:
        back = np.asarray(track(g, problem.T_goal, T_start), dtype=float).reshape(-1, g.size)
        if len(back) == 0:
            continue
        rev = back[::-1]
        paths.append(np.vstack([_joint_line(q_start, rev[0], step), rev[1:]]))
        if len(partial) > 1:
            paths.append(_meet(partial, tau_forward, rev, _nearest_tau(problem, rev), step))
    return paths


_POSTURE_WEIGHTS = (0.01, 1.0)


def _posture_path(problem: PathProblem, q_start: NDArray, q_goal: NDArray, weight: float):
    """Rows that follow the screw as a soft task beside a posture on the joint line to ``q_goal``.

    Row i targets ``T(i/k)`` and the posture ``q_start + (i/k)(q_goal - q_start)`` with cost
    ``weight`` (both arrive together, so the rows cannot stall); rows that converge on
    ``T_goal`` end it (or, if they do not get there, a joint line to ``q_goal``). Light weights
    stay near the screw, heavy ones near the joint line. The rows converging on the goal get 3
    QP iterations each (10 cost twice the time and gave the same starts, measured).
    """
    step, motion = problem.step, problem.motion
    k = max(
        math.ceil(float(np.max(np.abs(q_goal - q_start) / step))),
        math.ceil(float(np.linalg.norm(motion.twist)) / 0.02),
        1,
    )
    weights = QpWeights(position=1.0, orientation=0.5, damping=1e-6, posture=weight)
    q, rows = q_start.copy(), [q_start.copy()]
    targets = motion.at(np.arange(1, k + 1) / k)  # T(i/k), all at once
    for i in range(1, k + 1):
        tau = i / k
        lo = np.maximum(problem.lower, q - step) - q
        hi = np.minimum(problem.upper, q + step) - q
        T, J_s = problem.robot.kinematics(q)
        e = pose_error(T, targets[i - 1])
        ref = np.clip(q_start + tau * (q_goal - q_start) - q, lo, hi)
        dq = qp_step(point_jacobian(T, J_s), e, lo, hi, weights, ref, solver="daqp")
        if dq is not None:
            q = q + dq
        rows.append(q.copy())
    path = _polish_goal(problem, np.array(rows), max_rows=30, row_iterations=3)
    if _reaches(problem, path[-1]):
        return path
    return np.vstack([path, _joint_line(path[-1], q_goal, step)[1:]])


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
        [forward[: i + 1], _joint_line(forward[i], backward[j], step)[1:-1], backward[j:]]
    )


def _joint_line(q_a: NDArray, q_b: NDArray, step: NDArray) -> NDArray:
    """:func:`~sclerp_qp.planning.tracker.joint_line` as an (N, n) array."""
    return np.array(joint_line(q_a, q_b, step))


def _distances(problem: PathProblem, rows: NDArray, samples: int) -> tuple[NDArray, NDArray]:
    """The combined distance of each row's pose to the screw at ``samples`` taus, (N, samples)."""
    taus, (d,) = _distances_of(problem, [rows], samples)
    return taus, d


def _distances_of(
    problem: PathProblem, paths: Sequence[NDArray], samples: int
) -> tuple[NDArray, list[NDArray]]:
    """:func:`_distances` of several paths (N_i, n) at once: one FK batch, one pairwise pass.

    Each row's distances depend on that row alone, so the split results are those of one path
    at a time (the batch only saves the per-call overhead).
    """
    rows = np.concatenate(paths)
    poses = _poses(problem.robot, rows)
    taus = np.linspace(0.0, 1.0, samples)
    path = problem.motion.at(taus)
    d = np.linalg.norm(path[None, :, :3, 3] - poses[:, None, :3, 3], axis=2)
    d += problem.orientation_weight * pairwise_rotation_angles(poses[:, :3, :3], path[:, :3, :3])
    return taus, np.split(d, np.cumsum([len(r) for r in paths])[:-1])


def _nearest_tau(problem: PathProblem, rows: NDArray, samples: int = 101) -> NDArray:
    """Each row's nearest screw parameter for the combined measure, on a grid (no refinement)."""
    taus, d = _distances(problem, rows, samples)
    return taus[np.argmin(d, axis=1)]


def _monotone_tau(problem: PathProblem, rows: NDArray, samples: int = 101) -> NDArray:
    """The non-decreasing taus of ``rows`` (the last at 1) with the least sum of squared distances.

    A dynamic programme over a tau grid: ``cost[k, g] = d[k, g]^2 + min_{g' <= g} cost[k-1, g']``.
    (The rows' own nearest taus, made monotone by a running maximum, can put every row after an
    early visit near the goal at the goal's end of the screw.)
    """
    return _monotone_tau_and_error(problem, rows, samples)[0]


def _monotone_tau_and_error(
    problem: PathProblem, rows: NDArray, samples: int = 101
) -> tuple[NDArray, float]:
    """:func:`_monotone_tau` and the largest combined error of a row at its tau (FK only)."""
    return _monotone_fit(*_distances(problem, rows, samples))


def _monotone_fit(taus: NDArray, d: NDArray) -> tuple[NDArray, float]:
    """The DP of :func:`_monotone_tau` on the distances ``d`` (K, G) at the grid ``taus`` (G,),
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


# --- the optimiser ----------------------------------------------------------------------------


def optimize_path(
    problem: PathProblem,
    q_start: ArrayLike,
    initial: Sequence[NDArray],
    options: OptimizerOptions | None = None,
    separate_deviations: bool = True,
) -> OptimizedPath | None:
    """Optimise the initial paths toward the screw; the best verified result, or None.

    Each initial path (N_i, n), from ``q_start`` to a goal configuration (:func:`initial_paths`;
    the paths of other repairs are good ones too), is resampled to K waypoints; the
    ``options.prescreen`` with the smallest largest error are screened by a few SQP iterations at
    a coarse resolution, and the best ``options.keep`` of those are refined. Then each
    refined path is finished: rows clipped into the limits; the last row polished onto ``T_goal``
    (QP iterations within the limits and its step box; if that is not enough, up to 20 rows that
    converge on the goal are appended); joint-line rows inserted wherever a step exceeds the
    bound; the extra rows verified on every step (a violating step is subdivided; a candidate
    that still violates is dropped). The best is the one that reaches the goal with the smallest
    combined deviation (by FK); None if every candidate was dropped.

    With ``separate_deviations=False`` the result's ``deviation_position`` and
    ``deviation_orientation`` (the separate position and orientation deviations, one more FK
    pass and nearest-point search) are left NaN; its combined ``deviation`` is always set.

    The goal is a penalty rather than a hard linearised equality because the equality, with the
    trust region and the limits, can make a QP infeasible; the penalty keeps every QP feasible
    (the current path always is) and lets the goal configuration slide along its self-motion.

    Raises:
        InvalidInputError: If there is no initial path, or one does not start at ``q_start``
            or has the wrong width.
    """
    opts = options or OptimizerOptions()
    q0 = np.asarray(q_start, dtype=float)
    if len(initial) == 0:
        raise InvalidInputError("optimize_path needs at least one initial path")
    paths = []
    for i, rows in enumerate(initial):
        rows = np.asarray(rows, dtype=float)
        if rows.ndim != 2 or rows.shape[1] != q0.size or not np.allclose(rows[0], q0, atol=1e-12):
            raise InvalidInputError(
                f"initial path {i} must be an (N, {q0.size}) array starting at q_start"
            )
        paths.append(np.clip(rows, problem.lower, problem.upper))
    solves = 0
    fine_K = [_waypoints(rows, problem.step, opts.waypoints) for rows in paths]
    coarse_rows = [
        _resample(rows, max(4, math.ceil(K / opts.coarsening)))
        for rows, K in zip(paths, fine_K, strict=True)
    ]
    taus, distances = _distances_of(problem, coarse_rows, 101)
    coarse = []
    for i, (K, rows_c, d) in enumerate(zip(fine_K, coarse_rows, distances, strict=True)):
        tau, worst = _monotone_fit(taus, d)
        coarse.append((worst, i, K, rows_c, tau))
    coarse.sort(key=lambda c: c[0])  # the largest error before any QP: FK only
    screened = []
    for _, i, K, rows_c, tau in coarse[: opts.prescreen]:
        sqp = _Sqp(problem, q0, rows_c, opts, step_scale=K / len(rows_c), tau=tau)
        sqp.run(opts.screen_iterations)
        solves += sqp.solves
        screened.append((sqp.worst, i, K, sqp))
    screened.sort(key=lambda s: s[0])
    best: OptimizedPath | None = None
    for _, i, K, coarse in screened[: opts.keep]:
        fine = _Sqp(problem, q0, _upsample(coarse.best_rows, K), opts)
        fine.warm_start(coarse)
        fine.run(opts.iterations)
        solves += fine.solves
        result = _finish(problem, q0, fine.best_rows, i, paths[i][-1])
        if result is None:
            continue
        if best is None or (result.reached, -result.deviation) > (best.reached, -best.deviation):
            best = result
    if best is None:
        return None
    if separate_deviations:
        best = _with_screw_deviation(problem, best)
    return best._replace(qp_solves=solves)


POSITION_PASS_WEIGHT = 0.02
"""The orientation weight ``w`` (m/rad) of :func:`tighten_position`'s pass: low enough that the
position leads, not zero, so that the orientation stays near the screw's where it can."""

POSITION_PASS_SLACK = 0.05
"""The most the position pass may raise the combined deviation, as a fraction of it."""


def tighten_position(
    problem: PathProblem,
    q_start: ArrayLike,
    first: OptimizedPath,
    initial: Sequence[NDArray],
    options: OptimizerOptions | None = None,
    ceiling: float = math.inf,
) -> OptimizedPath:
    """``first``, or a path as far from the screw in the combined measure but nearer in position.

    The combined measure ``c = |e_p| + 0.1 |e_w|`` leaves the position free wherever the largest
    ``c`` is set by an orientation detour the limits force (a wrist that must unwind): rows away
    from it may stray by up to that largest ``c``, e.g. 169 mm in position with the same
    307 mm-eq that a path within 7 mm has (measured, Baxter). This pass optimises the initial
    paths and ``first`` again with orientation weight :data:`POSITION_PASS_WEIGHT` and keeps the
    result if it reaches the goal, is nearer in position (``p_2 < p_1``) and costs little in the
    combined measure:

    .. math::

        c_2 \\le \\min(c_1 + \\min(p_1 - p_2, \\; s \\, c_1), \\; \\text{ceiling}),

    with ``s`` = :data:`POSITION_PASS_SLACK` (the combined deviation rises by no more than the
    position falls, nor by more than 5%); ``ceiling`` is e.g. the combined deviation of the other
    repairs' paths, so that the result stays the best of those too. Every figure by FK.

    Args:
        problem: The path problem (its ``orientation_weight`` that of ``first``).
        q_start: The start configuration.
        first: :func:`optimize_path`'s result on ``initial``, reaching the goal.
        initial: The initial paths.
        options: The optimiser's options.
        ceiling: The largest combined deviation a kept path may have (m-eq).

    Returns:
        The path kept, its ``deviation_position`` and ``deviation_orientation`` set, its
        ``qp_solves`` those of both passes.
    """
    first = _with_screw_deviation(problem, first)
    if first.deviation_position <= 2.0 * problem.position_tolerance:
        return first  # on the screw in position: nothing to gain
    low = problem._replace(orientation_weight=POSITION_PASS_WEIGHT)
    second = optimize_path(low, q_start, [*initial, first.rows], options)
    if second is None:
        return first
    solves = first.qp_solves + second.qp_solves
    c2 = _combined_deviation(problem, second.rows, ORIENTATION_WEIGHT)
    p1, p2, c1 = first.deviation_position, second.deviation_position, first.deviation
    allowed = min(c1 + min(p1 - p2, POSITION_PASS_SLACK * c1), ceiling)
    if second.reached and p2 < p1 and c2 <= allowed:
        return second._replace(deviation=c2, qp_solves=solves)
    return first._replace(qp_solves=solves)


def _waypoints(rows: NDArray, step: NDArray, minimum: int) -> int:
    """Rows K so that the path resampled to K rows moves at most 70% of ``step`` a row."""
    length = float(np.sum(np.max(np.abs(np.diff(rows, axis=0)) / step, axis=1)))
    return max(minimum, math.ceil(length / 0.7))


def _resample(rows: NDArray, K: int) -> NDArray:
    """K rows after ``rows[0]`` at equal steps of the step-normalised arc length, (K, n)."""
    seg = np.max(np.abs(np.diff(rows, axis=0)), axis=1) if len(rows) > 1 else np.zeros(0)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0.0:
        return np.repeat(rows[-1:], K, axis=0)
    targets = np.linspace(0.0, s[-1], K + 1)[1:]
    return np.stack([np.interp(targets, s, rows[:, j]) for j in range(rows.shape[1])], axis=1)


def _upsample(rows: NDArray, K: int) -> NDArray:
    """K rows after ``rows[0]`` by linear interpolation in the row index of ``rows``, (K, n)."""
    x = np.linspace(0.0, 1.0, len(rows))
    xs = np.linspace(0.0, 1.0, K + 1)[1:]
    return np.stack([np.interp(xs, x, rows[:, j]) for j in range(rows.shape[1])], axis=1)


class _Terms(NamedTuple):
    """Every waypoint's error and its linearisation at the current iterate."""

    e: NDArray  # (K, 6) world-frame error [p(tau) - p; log(R(tau) R^T)]
    c: NDArray  # (K,) combined error |e_p| + w |e_w|
    M: NDArray  # (K, 6, n + 1) d e / d [q_k, tau_k]
    g: NDArray  # (K, n + 1) gradient of c_k (smoothed norms)
    C: NDArray  # (K, n + 1, n + 1) Gauss-Newton curvature of c_k (PSD)


_EPS_P, _EPS_W = 1e-6, 1e-5  # smoothing of the norms' gradients at zero (m, rad)
_MIN_SCALE = 2e-5  # the smallest error scale s the weights are relative to (m)
_STEP_MARGIN = 0.995  # the QP keeps each step this fraction of the bound (OSQP's tolerance)
_VIOLATION = 10.0  # the exact penalty on an extra row's violation, per metre-equivalent

_FINE_MIN_RADIUS = 0.03  # the smallest trust region a refined path starts with


# --- QP backends ------------------------------------------------------------------------------


class _QpBackend:
    """One candidate's QP solver: set up on the first QP (or a new pattern), then updated.

    ``solve(P, q, A, lo, hi, nv, new, fresh)`` takes the QP ``min 0.5 x'Px + q'x, lo <= Ax <= hi``
    (``P`` its upper triangle, CSC; the first ``nv`` rows of ``A`` the identity, the variables'
    boxes), ``new`` if the sparsity pattern changed (set up again), ``fresh`` if ``P``, ``q``
    and ``A`` changed (else only the bounds did: a trust-region retry). It returns ``(x, y)``,
    the step and the multipliers of A's rows in OSQP's sign convention (> 0 at an active upper
    bound), or None if it has no usable step.
    """

    name: str

    def solve(self, P, q, A, lo, hi, nv: int, new: bool, fresh: bool):  # pragma: no cover
        raise NotImplementedError


_OSQP = {
    "verbose": False,
    "eps_abs": 1e-4,
    "eps_rel": 1e-4,
    "max_iter": 100,
    "polishing": True,
    "warm_starting": True,
    "adaptive_rho": True,
    "check_termination": 10,
}

_USABLE = ("solved", "solved inaccurate", "maximum iterations reached")
"""OSQP outcomes whose iterate is a usable step (the ratio test judges it by FK anyway)."""


class _OsqpBackend(_QpBackend):
    """OSQP (ADMM), warm-started, to a moderate accuracy (it stops at 100 iterations)."""

    name = "osqp"

    def __init__(self) -> None:
        self._solver: osqp.OSQP | None = None

    def solve(self, P, q, A, lo, hi, nv: int, new: bool, fresh: bool):
        if self._solver is None or new:
            self._solver = osqp.OSQP()
            self._solver.setup(P, q, A, lo, hi, **_OSQP)
        elif fresh:
            self._solver.update(q=q, l=lo, u=hi, Px=P.data, Ax=A.data)
        else:  # only the bounds change: OSQP does not refactor
            self._solver.update(l=lo, u=hi)
        res = self._solver.solve(raise_error=False)
        if res.info.status not in _USABLE or res.x is None:
            return None
        x = np.asarray(res.x)
        return (x, np.asarray(res.y)) if np.all(np.isfinite(x)) else None


_PIQP = {"eps_abs": 1e-6, "eps_rel": 1e-7, "preconditioner_iter": 3, "verbose": False}


class _PiqpBackend(_QpBackend):
    """PIQP (a sparse proximal interior point method), to near-exact accuracy in ~13 iterations.

    The identity rows of ``A`` become PIQP's variable bounds and the rest its inequality rows
    ``h_l <= G x <= h_u``; its banded KKT system is factorised by the multistage solver.
    """

    name = "piqp"

    def __init__(self) -> None:
        import piqp  # optional: OSQP is the fallback

        self._piqp = piqp
        self._solver = None

    def solve(self, P, q, A, lo, hi, nv: int, new: bool, fresh: bool):
        piqp = self._piqp
        if self._solver is None or new:
            self._solver = piqp.SparseSolver()
            for key, value in _PIQP.items():
                setattr(self._solver.settings, key, value)
            self._solver.settings.kkt_solver = piqp.KKTSolver.sparse_multistage
            G = A[nv:].tocsc()
            self._solver.setup(P, q, None, None, G, lo[nv:], hi[nv:], lo[:nv], hi[:nv])
        elif fresh:
            G = A[nv:].tocsc()
            self._solver.update(P=P, c=q, G=G, h_l=lo[nv:], h_u=hi[nv:], x_l=lo[:nv], x_u=hi[:nv])
        else:
            self._solver.update(h_l=lo[nv:], h_u=hi[nv:], x_l=lo[:nv], x_u=hi[:nv])
        status = self._solver.solve()
        if status in (piqp.PIQP_PRIMAL_INFEASIBLE, piqp.PIQP_DUAL_INFEASIBLE):
            raise _Unsolved(str(status))
        if status not in (piqp.PIQP_SOLVED, piqp.PIQP_MAX_ITER_REACHED):
            raise RuntimeError(f"PIQP failed: {status}")
        r = self._solver.result
        x = np.array(r.x)
        if not np.all(np.isfinite(x)):
            return None
        y = np.concatenate([np.subtract(r.z_bu, r.z_bl), np.subtract(r.z_u, r.z_l)])
        return x, y


class _Unsolved(Exception):
    """A backend found this QP infeasible (e.g. step rows a coarse start breaks by more than the
    trust region allows)."""


class _FallbackBackend(_QpBackend):
    """``primary``; OSQP for a QP it finds infeasible, and for the rest of the candidate once it
    fails otherwise (raises).

    On an infeasible QP OSQP's iterate at its iteration cap is the step the optimiser had before
    PIQP (the ratio test judges it), where None would shrink the trust region, which cannot
    help step rows broken by more than it.
    """

    def __init__(self, primary: _QpBackend) -> None:
        self.primary, self.fallback = primary, _OsqpBackend()
        self.name = primary.name
        self.failed = False

    def solve(self, P, q, A, lo, hi, nv: int, new: bool, fresh: bool):
        if not self.failed:
            try:
                return self.primary.solve(P, q, A, lo, hi, nv, new, fresh)
            except _Unsolved:  # this QP only
                return _OsqpBackend().solve(P, q, A, lo, hi, nv, True, True)
            except Exception:  # any other failure of the primary: OSQP takes over
                pass
            self.failed = True
            self.name = self.fallback.name
            new = True
        return self.fallback.solve(P, q, A, lo, hi, nv, new, fresh)


@functools.cache
def piqp_available() -> bool:
    """True if PIQP imports (it is then the default backend)."""
    try:
        import piqp  # noqa: F401
    except ImportError:
        return False
    return True


def _backend(solver: str) -> _QpBackend:
    """A fresh backend for one candidate (``solver`` one of :data:`~.optimizer_options.SOLVERS`)."""
    if solver == "osqp" or not piqp_available():
        return _OsqpBackend()
    return _FallbackBackend(_PiqpBackend())


class _Sqp:
    """The sequential-QP state of one candidate path of K waypoints (q_start not counted).

    Variables of the QP (the step ``delta`` from the iterate): one block ``[dq_k (n), dtau_k]``
    per waypoint (the last ``dtau`` fixed at 0), then the epigraph ``t`` (m), then with extra rows
    one slack per waypoint. The objective, in metres, is ``t`` plus the mean term (weights
    relative to the current largest error), the smoothness term and, with extra rows, the exact
    penalty of their slacks; the merit of the ratio test is the same with the true errors.
    """

    def __init__(
        self,
        problem: PathProblem,
        q_start: NDArray,
        rows: NDArray,
        opts: OptimizerOptions,
        step_scale: float = 1.0,
        tau: NDArray | None = None,
    ) -> None:
        self.problem, self.opts, self.q_start = problem, opts, q_start
        self._W = np.repeat([1.0, problem.orientation_weight], 3)  # |W e_k| weighs e_k like c_k
        self.K, self.n = rows.shape
        self.step = _STEP_MARGIN * step_scale * problem.step
        self.Q = rows.copy()
        self.tau = _monotone_tau(problem, rows) if tau is None else np.array(tau, dtype=float)
        self.tau[-1] = 1.0
        self.radius = opts.trust_region
        self.lam = np.zeros(self.K)  # multipliers of the epigraph rows (sum 1 once solved)
        self.solves = 0
        self._backend = _backend(opts.solver)
        self._shape: tuple | None = None
        self.terms = self._terms(self.Q, self.tau)
        self.worst = float(self.terms.c.max())
        self.best_rows = self.rows_with_start
        self._build_constant()

    def warm_start(self, coarse: _Sqp) -> None:
        """Start from a screened path's trust region and its epigraph multipliers.

        A refined path is the screened one upsampled, so the screened path's trust region (at
        least ``_FINE_MIN_RADIUS``) and multipliers ``lambda`` (spread over the finer rows, same
        sum) fit it: the first QPs get the minimax's curvature ``sum_k lambda_k C_k`` instead of
        none, and do not waste their retries on a radius the screening already shrank.
        """
        self.radius = min(self.opts.trust_region, max(coarse.radius, _FINE_MIN_RADIUS))
        lam = _upsample(np.concatenate([[0.0], coarse.lam])[:, None], self.K)[:, 0]
        if lam.sum() > 0.0:
            self.lam = lam * (coarse.lam.sum() / lam.sum())

    @property
    def rows_with_start(self) -> NDArray:
        return np.vstack([self.q_start, self.Q])

    # -- the model ---------------------------------------------------------------------------

    def _terms(self, Q: NDArray, tau: NDArray) -> _Terms:
        K, n = Q.shape
        T, J = batch_kinematics(self.problem.robot, Q)
        Tt = self.problem.motion.at(tau)
        p, R = T[:, :3, 3], T[:, :3, :3]
        Rt = Tt[:, :3, :3]
        e = np.empty((K, 6))
        e[:, :3] = Tt[:, :3, 3] - p
        e[:, 3:] = rotation_vectors(Rt @ np.swapaxes(R, 1, 2))
        Jw = J[:, 3:]
        Jp = J[:, :3] - cross(p[:, None, :], np.swapaxes(Jw, 1, 2)).swapaxes(1, 2)
        xi = self.problem.motion.twist
        M = np.empty((K, 6, n + 1))
        M[:, :3, :n] = -Jp
        M[:, :3, n] = Rt @ xi[3:]
        Jl_inv = left_jacobian_inverse(e[:, 3:])
        M[:, 3:, :n] = -np.swapaxes(Jl_inv, 1, 2) @ Jw  # J_r^-1(phi) = J_l^-1(phi)^T
        M[:, 3:, n] = (Jl_inv @ (Rt @ xi[:3])[:, :, None])[:, :, 0]
        c = np.linalg.norm(e[:, :3], axis=1)
        w_r = self.problem.orientation_weight
        c += w_r * np.linalg.norm(e[:, 3:], axis=1)
        g = np.zeros((K, n + 1))
        C = np.zeros((K, n + 1, n + 1))
        for part, eps, w in ((slice(0, 3), _EPS_P, 1.0), (slice(3, 6), _EPS_W, w_r)):
            # |e + M d| ~ |e| + u.M d + 0.5 d' M' (I - u u') M d / |e|, u = e / |e|
            ep, Mp = e[:, part], M[:, part]
            rho = np.sqrt(np.sum(ep**2, axis=1) + eps**2)
            uM = np.einsum("ki,kij->kj", ep / rho[:, None], Mp)
            g += w * uM
            MM = np.einsum("kij,kil->kjl", Mp, Mp)
            C += (w / rho)[:, None, None] * (MM - uM[:, :, None] * uM[:, None, :])
        return _Terms(e, c, M, g, C)

    def _weights(self, scale: float) -> NDArray:
        """Per-waypoint weight of ``|W e_k|^2`` (1/m): relative to the error scale."""
        a = np.full(self.K, self.opts.mean_weight / (self.K * scale))
        a[-1] = self.opts.goal_weight / scale
        return a

    def _second_differences(self, Q: NDArray) -> NDArray:
        full = np.vstack([self.q_start, Q])
        return full[2:] - 2.0 * full[1:-1] + full[:-2]

    def _merit(self, terms: _Terms, Q: NDArray, violation: float, scale: float) -> float:
        We = terms.e * self._W
        return float(
            terms.c.max()
            + 0.5 * np.sum(self._weights(scale) * np.sum(We**2, axis=1))
            + 0.5 * self.opts.smooth_weight * scale * np.sum(self._second_differences(Q) ** 2)
            + _VIOLATION * violation
        )

    # -- the QP's structure ------------------------------------------------------------------

    def _build_constant(self) -> None:
        self.t_index = self.K * (self.n + 1)
        (
            self._P_rows_bd,
            self._P_cols_bd,
            self._iu,
            self._ju,
            self._P_rows_s,
            self._P_cols_s,
            self._P_vals_s,
            self._D,
        ) = _constant_structure(self.K, self.n, self.opts.smooth_weight)
        self._Dt = self._D.T  # D^T (CSR), formed once: scipy's transpose costs ~0.4 ms a call
        self._patterns: dict = {}

    def _matrix(self, key: tuple, rows: NDArray, cols: NDArray, vals: NDArray, nc: int, nr: int):
        """The CSC matrix of COO triplets, the pattern sorted once per ``key`` (same layout)."""
        pattern = self._patterns.get(key)
        if pattern is None:
            pattern = self._patterns[key] = _Pattern(rows, cols, nc, nr)
        return pattern.matrix(vals)

    def _qp(self, terms: _Terms, scale: float, G_rows: list | None):
        """The QP data (P, q, A, and the bounds' constant part) at the current iterate."""
        K, n = self.K, self.n
        b = n + 1
        nv = self.t_index + 1 + (K if G_rows is not None else 0)
        a = self._weights(scale)
        WM = terms.M * self._W[None, :, None]
        H = a[:, None, None] * np.einsum("kij,kil->kjl", WM, WM)
        H += self.lam[:, None, None] * terms.C  # the Lagrangian's curvature of the largest rows
        H[:, np.arange(n), np.arange(n)] += 1e-4 * a[0]
        H[:, n, n] += 1e-4 * a[0]
        H[-1, n, :] = H[-1, :, n] = 0.0
        H[-1, n, n] = 1.0  # the last tau is fixed; keep P's pattern
        P_vals = np.concatenate([H[:, self._iu, self._ju].ravel(), scale * self._P_vals_s])
        P_rows = np.concatenate([self._P_rows_bd, self._P_rows_s])
        P_cols = np.concatenate([self._P_cols_bd, self._P_cols_s])
        P = self._matrix(("P", nv), P_rows, P_cols, P_vals, nv, nv)
        lin = np.zeros(nv)
        grad = a[:, None] * np.einsum("kij,ki->kj", WM, terms.e * self._W)
        # Smoothness: 0.5 s |D (Q + dQ) + d0|^2 with d0 the q_start column's part.
        r0 = self._second_differences(self.Q)
        gs = self.opts.smooth_weight * scale * np.asarray(self._Dt @ r0)
        grad[:, :n] += gs
        grad[-1, n] = 0.0
        lin[: K * b] = grad.ravel()
        lin[self.t_index] = 1.0
        # A: identity (boxes), steps, tau order, epigraph, extra rows.
        rows, cols, vals = [np.arange(nv)], [np.arange(nv)], [np.ones(nv)]
        qidx = (np.arange(K)[:, None] * b + np.arange(n)[None]).ravel()  # dq_k,j
        r = nv
        rows += [r + np.arange(K * n), r + np.arange(n, K * n)]
        cols += [qidx, qidx[:-n] if K > 1 else qidx[:0]]
        vals += [np.ones(K * n), -np.ones((K - 1) * n)]
        r += K * n
        tidx = np.arange(K) * b + n
        rows += [r + np.arange(K - 1), r + np.arange(K - 1)]
        cols += [tidx[1:], tidx[:-1]]
        vals += [np.ones(K - 1), -np.ones(K - 1)]
        r += K - 1
        blk = (np.arange(K)[:, None] * b + np.arange(b)[None]).ravel()
        rows += [r + np.repeat(np.arange(K), b), r + np.arange(K)]
        cols += [blk, np.full(K, self.t_index)]
        vals += [terms.g.ravel(), -np.ones(K)]
        r += K
        extra_l, extra_u = [], []
        if G_rows is not None:
            d = np.diff(self.rows_with_start, axis=0)
            for k, (G, h) in enumerate(G_rows):
                m = len(h)
                if m == 0:
                    continue
                rr = r + np.repeat(np.arange(m), n)
                cc = np.tile(np.arange(n), m) + k * b
                rows.append(rr)
                cols.append(cc)
                vals.append(G.ravel())
                if k > 0:
                    rows.append(rr)
                    cols.append(cc - b)
                    vals.append(-G.ravel())
                rows.append(r + np.arange(m))
                cols.append(np.full(m, self.t_index + 1 + k))
                vals.append(-np.ones(m))
                extra_l.append(np.full(m, -np.inf))
                extra_u.append(h - G @ d[k])
                r += m
        key = ("A", nv, r, None if G_rows is None else tuple(len(h) for _, h in G_rows))
        coo = (np.concatenate(rows), np.concatenate(cols), np.concatenate(vals))
        A = self._matrix(key, *coo, nv, r)
        extra = (
            (np.concatenate(extra_l), np.concatenate(extra_u)) if extra_l else (np.zeros(0),) * 2
        )
        return P, lin, A, nv, extra

    def _bounds(self, terms: _Terms, radius: float, nv: int, extra) -> tuple[NDArray, NDArray]:
        K, n = self.K, self.n
        b = n + 1
        pb = self.problem
        lo = np.empty((K, b))
        hi = np.empty((K, b))
        lo[:, :n] = np.maximum(pb.lower - self.Q, -radius)
        hi[:, :n] = np.minimum(pb.upper - self.Q, radius)
        rt = 0.5 * radius
        lo[:, n] = np.maximum(-self.tau, -rt)
        hi[:, n] = np.minimum(1.0 - self.tau, rt)
        lo[-1, n] = hi[-1, n] = 0.0
        l_box = np.concatenate([lo.ravel(), [0.0], np.zeros(nv - self.t_index - 1)])
        u_box = np.concatenate([hi.ravel(), [np.inf], np.full(nv - self.t_index - 1, np.inf)])
        d = np.diff(self.rows_with_start, axis=0)
        l_step = (-self.step - d).ravel()
        u_step = (self.step - d).ravel()
        l_tau = self.tau[:-1] - self.tau[1:]
        u_tau = np.full(K - 1, np.inf)
        l_epi = np.full(K, -np.inf)
        u_epi = -terms.c
        return (
            np.concatenate([l_box, l_step, l_tau, l_epi, extra[0]]),
            np.concatenate([u_box, u_step, u_tau, u_epi, extra[1]]),
        )

    # -- the iteration -----------------------------------------------------------------------

    def _extra_rows(self, rows_with_start: NDArray) -> tuple[list | None, float]:
        """Each step's extra rows (at the row before) and the sum of the steps' violations."""
        fn = self.problem.row_constraints
        if fn is None:
            return None, 0.0
        out, total = [], 0.0
        d = np.diff(rows_with_start, axis=0)
        for k in range(self.K):
            got = fn(rows_with_start[k])
            if got is None:
                G, h = np.zeros((0, self.n)), np.zeros(0)
            else:
                G, h = np.atleast_2d(np.asarray(got[0], float)), np.asarray(got[1], float)
                if len(h):
                    total += max(0.0, float(np.max(G @ d[k] - h)))
            out.append((G, h))
        return out, total

    def run(self, iterations: int) -> None:
        """Up to ``iterations`` accepted or rejected trust-region steps."""
        G_rows, violation = self._extra_rows(self.rows_with_start)
        history = [self.worst]
        for _ in range(iterations):
            scale = max(float(self.terms.c.max()), _MIN_SCALE)
            merit = self._merit(self.terms, self.Q, violation, scale)
            P, lin, A, nv, extra = self._qp(self.terms, scale, G_rows)
            lin_full = lin.copy()
            if G_rows is not None:
                lin_full[self.t_index + 1 :] = _VIOLATION
            signature = (nv, A.shape, None if G_rows is None else tuple(len(h) for _, h in G_rows))
            accepted = False
            for attempt in range(4):
                lo, hi = self._bounds(self.terms, self.radius, nv, extra)
                x = self._solve(P, lin_full, A, lo, hi, signature, fresh=attempt == 0)
                if x is None:
                    self.radius *= 0.3
                    continue
                delta = x[: self.t_index].reshape(self.K, self.n + 1)
                dQ, dtau = delta[:, : self.n], delta[:, self.n]
                model = self._model(self.terms, dQ, dtau, scale, x, G_rows)
                predicted = merit - model
                if predicted <= 1e-4 * merit:
                    return  # converged: the model sees no decrease
                Q = np.clip(self.Q + dQ, self.problem.lower, self.problem.upper)
                tau = np.clip(self.tau + dtau, 0.0, 1.0)
                tau = np.maximum.accumulate(tau)
                tau[-1] = 1.0
                terms = self._terms(Q, tau)
                G_new, violation_new = self._extra_rows(np.vstack([self.q_start, Q]))
                actual = merit - self._merit(terms, Q, violation_new, scale)
                ratio = actual / predicted
                if ratio > 0.1:
                    self.Q, self.tau, self.terms = Q, tau, terms
                    epi = nv + self.K * self.n + self.K - 1
                    self.lam = np.maximum(self._duals[epi : epi + self.K], 0.0)
                    G_rows, violation = G_new, violation_new
                    big = float(np.abs(dQ).max()) > 0.8 * self.radius
                    if ratio > 0.75 and big:
                        self.radius = min(2.0 * self.radius, 1.0)
                    elif ratio < 0.25:
                        self.radius *= 0.5
                    accepted = True
                    break
                self.radius *= 0.3
            if violation <= 1e-9 and float(self.terms.c.max()) <= self.worst:
                self.worst = float(self.terms.c.max())
                self.best_rows = self.rows_with_start
            if not accepted or self.radius < 1e-6:
                return
            history.append(self.worst)
            if len(history) > 2 and history[-3] - history[-1] <= self.opts.stall * history[-1]:
                return  # stalled: two iterations gained less than ``stall`` of the error

    def _model(self, terms: _Terms, dQ, dtau, scale, x, G_rows) -> float:
        delta = np.concatenate([dQ, dtau[:, None]], axis=1)
        c_lin = terms.c + np.sum(terms.g * delta, axis=1)
        e_lin = terms.e + np.einsum("kij,kj->ki", terms.M, delta)
        r = self._second_differences(self.Q + dQ)
        slack = 0.0
        if G_rows is not None:
            slack = float(np.sum(np.maximum(x[self.t_index + 1 :], 0.0)))
        return float(
            max(float(c_lin.max()), 0.0)
            + 0.5 * float(np.einsum("k,kj,kjl,kl->", self.lam, delta, terms.C, delta))
            + 0.5 * np.sum(self._weights(scale) * np.sum((e_lin * self._W) ** 2, axis=1))
            + 0.5 * self.opts.smooth_weight * scale * np.sum(r**2)
            + _VIOLATION * slack
        )

    def _solve(self, P, lin, A, lo, hi, signature: tuple, fresh: bool) -> NDArray | None:
        """Solve by the candidate's backend (set up again only when the pattern changes)."""
        self.solves += 1
        new = signature != self._shape
        self._shape = signature
        got = self._backend.solve(P, lin, A, lo, hi, len(lin), new, fresh)
        if got is None:
            return None
        x, self._duals = got
        return x


@functools.lru_cache(maxsize=32)
def _constant_structure(K: int, n: int, smooth_weight: float) -> tuple:
    """The QP's fixed index layout for K waypoints of n joints (shared by every candidate).

    P: a dense upper triangle per ``(n+1)``-block, plus the smoothness couplings of each joint
    (``D`` the second-difference operator over the waypoints, ``q_start`` column dropped).
    """
    b = n + 1
    iu, ju = np.triu_indices(b)
    blocks = np.arange(K)[:, None] * b
    rows_bd = (blocks + iu[None]).ravel()
    cols_bd = (blocks + ju[None]).ravel()
    D = sp.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(K - 1, K + 1)).tocsc()[:, 1:]
    if K < 2:
        D = sp.csc_matrix((0, K))
    S = sp.kron(D.T @ D, sp.eye(n)).tocoo()  # over the q's only, (K n) x (K n)
    keep = S.row <= S.col
    qi = lambda r: (r // n) * b + r % n  # noqa: E731
    vals_s = smooth_weight * S.data[keep]
    return rows_bd, cols_bd, iu, ju, qi(S.row[keep]), qi(S.col[keep]), vals_s, D


class _Pattern:
    """A CSC sparsity pattern of COO triplets: sorted once, filled often.

    Duplicates are summed and stored zeros kept, so the pattern is fixed and OSQP can update
    its matrices in place.
    """

    def __init__(self, rows: NDArray, cols: NDArray, n_cols: int, n_rows: int) -> None:
        key = cols.astype(np.int64) * n_rows + rows
        uniq, self.inv = np.unique(key, return_inverse=True)
        self.size = len(uniq)
        self.indices = (uniq % n_rows).astype(np.int32)
        self.indptr = np.searchsorted(uniq // n_rows, np.arange(n_cols + 1)).astype(np.int32)
        self.shape = (n_rows, n_cols)

    def matrix(self, vals: NDArray) -> sp.csc_matrix:
        data = np.bincount(self.inv, weights=vals, minlength=self.size)
        return sp.csc_matrix((data, self.indices, self.indptr), shape=self.shape, copy=False)


# --- finishing --------------------------------------------------------------------------------


def _finish(
    problem: PathProblem, q_start: NDArray, rows: NDArray, candidate: int, q_goal: NDArray
) -> OptimizedPath | None:
    """Clip, polish the goal, densify, verify the extra rows; the combined deviation by FK.

    If the polish does not reach the goal, a joint line to ``q_goal`` (the candidate's own last
    row before optimisation) follows, when that configuration reaches it.
    """
    rows = np.clip(rows, problem.lower, problem.upper)
    rows[0] = q_start
    rows = _polish_goal(problem, rows)
    if not _reaches(problem, rows[-1]) and _reaches(problem, q_goal):
        rows = np.vstack([rows, np.clip(q_goal, problem.lower, problem.upper)])
    rows = _densify(rows, problem.step)
    rows = _verify_rows(problem, rows)
    if rows is None:
        return None
    dev = _combined_deviation(problem, rows, problem.orientation_weight)
    return OptimizedPath(rows, _reaches(problem, rows[-1]), dev, math.nan, math.nan, candidate, 0)


def _combined_deviation(problem: PathProblem, rows: NDArray, weight: float) -> float:
    """The largest combined deviation of ``rows`` from the screw (m-eq, by FK), orientation
    weighted by ``weight`` (m/rad)."""
    poses = _poses(problem.robot, rows)
    return float(combined_deviations(poses, problem.motion.at(0.0), problem.T_goal, weight).max())


def _with_screw_deviation(problem: PathProblem, path: OptimizedPath) -> OptimizedPath:
    """``path`` with its position and orientation deviations (by FK), for the chosen one only."""
    poses = _poses(problem.robot, path.rows)
    dev_p, dev_r = screw_deviation(poses, problem.motion.at(0.0), problem.T_goal)
    return path._replace(deviation_position=dev_p, deviation_orientation=dev_r)


def _reaches(problem: PathProblem, q: NDArray) -> bool:
    """True if ``T_world_ee(q)`` is within both tolerances of ``T_goal``."""
    e = pose_error(problem.robot.kinematics(q)[0], problem.T_goal)
    return bool(
        np.linalg.norm(e[:3]) <= problem.position_tolerance
        and np.linalg.norm(e[3:]) <= problem.orientation_tolerance
    )


_POLISH = QpWeights(position=1.0, orientation=0.5, damping=1e-8, posture=0.0)


def _polish_goal(
    problem: PathProblem, rows: NDArray, max_rows: int = 20, row_iterations: int = 10
) -> NDArray:
    """Drive the last row onto ``T_goal`` (a third of the tolerances) within its step box.

    Up to ``row_iterations`` QP iterations move the last row inside the limits and within the
    step of the row before it; if that does not reach, rows that converge on the goal are
    appended, each of up to ``row_iterations`` iterations (the last allowed one of 10).
    """
    tol = (0.3 * problem.position_tolerance, 0.3 * problem.orientation_tolerance)
    rows = rows.copy()
    out = [rows]
    anchor = rows[-2] if len(rows) > 1 else rows[-1]
    q = rows[-1].copy()
    for extra in range(max_rows + 1):
        lo = np.maximum(problem.lower, anchor - problem.step)
        hi = np.minimum(problem.upper, anchor + problem.step)
        if extra == 0 and len(rows) == 1:
            lo, hi = q, q
        for _ in range(row_iterations if extra < max_rows else 10):
            T, J_s = problem.robot.kinematics(q)
            e = pose_error(T, problem.T_goal)
            if np.linalg.norm(e[:3]) <= tol[0] and np.linalg.norm(e[3:]) <= tol[1]:
                break
            dq = qp_step(point_jacobian(T, J_s), e, lo - q, hi - q, _POLISH, solver="daqp")
            if dq is None or np.abs(dq).max() < 1e-14:
                break
            q = np.clip(q + dq, lo, hi)
        if extra == 0:
            rows[-1] = q
        else:
            out.append(q[None].copy())
        T = problem.robot.kinematics(q)[0]
        e = pose_error(T, problem.T_goal)
        if np.linalg.norm(e[:3]) <= tol[0] and np.linalg.norm(e[3:]) <= tol[1]:
            break
        anchor = q.copy()
    return np.vstack(out)


def _densify(rows: NDArray, step: NDArray) -> NDArray:
    """Insert joint-line rows wherever a step exceeds ``step`` (then every step is within it)."""
    out = [rows[:1]]
    for a, b in itertools.pairwise(rows):
        if np.all(np.abs(b - a) <= step):
            out.append(b[None])
        else:
            out.append(_joint_line(a, b, step)[1:])
    return np.vstack(out)


def _verify_rows(problem: PathProblem, rows: NDArray, depth: int = 4) -> NDArray | None:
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
    got = fn(a)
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


# --- helpers ----------------------------------------------------------------------------------


def _poses(robot: Kinematic, rows: NDArray) -> NDArray:
    return batch_kinematics(robot, rows)[0]
