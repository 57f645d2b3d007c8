"""The whole-path optimiser's driver: candidates screened coarse, the best refined and finished.

Several initial paths (:func:`~.starts.initial_paths`) are ranked by their largest error before
any QP (forward kinematics only); the best are screened by a few SQP iterations (:mod:`.sqp`) at a
quarter of the waypoints (and four times the step bound), and the best of those refined at full
resolution, warm-started from the screened path's trust region and epigraph multipliers, then
finished (:mod:`.finish`). A candidate's SQP stops as soon as it stalls. Where the result leaves
the screw in position, :func:`tighten_position` looks for a path as far in the combined measure
but nearer in position.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import InvalidInputError
from ...geometry.se3 import ORIENTATION_WEIGHT
from .finish import combined_deviation, finish, with_screw_deviation
from .problem import OptimizedPath, OptimizerOptions, PathProblem
from .sqp import Sqp, upsample
from .tau import distances_of, monotone_fit


def optimize_path(
    problem: PathProblem,
    q_start: ArrayLike,
    initial: Sequence[NDArray],
    options: OptimizerOptions | None = None,
    separate_deviations: bool = True,
    deadline: float = math.inf,
) -> OptimizedPath | None:
    """Optimise the initial paths toward the screw; the best verified result, or None.

    Each initial path (N_i, n), from ``q_start`` to a goal configuration
    (:func:`~.starts.initial_paths`; the paths of other repairs are good ones too), is resampled
    to K waypoints; the ``options.prescreen`` with the smallest largest error are screened by a
    few SQP iterations at a coarse resolution, and the best ``options.keep`` of those are
    refined. Then each
    refined path is finished: rows clipped into the limits; the last row polished onto ``T_goal``
    (QP iterations within the limits and its step box; if that is not enough, up to 20 rows that
    converge on the goal are appended); joint-line rows inserted wherever a step exceeds the
    bound; the extra rows verified on every step (a violating step is subdivided; a candidate
    that still violates is dropped). The best is the one that reaches the goal with the smallest
    combined deviation (by FK); None if every candidate was dropped.

    With ``separate_deviations=False`` the result's ``deviation_position`` and
    ``deviation_orientation`` (the separate position and orientation deviations, one more FK
    pass and nearest-point search) are left NaN; its combined ``deviation`` is always set.

    With a ``deadline`` (``time.perf_counter()`` seconds) no candidate is screened or refined
    and no SQP iteration starts after it (at least one candidate is refined and finished, from
    where its iterations stopped); the result then says ``out_of_time``.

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
        resample(rows, max(4, math.ceil(K / opts.coarsening)))
        for rows, K in zip(paths, fine_K, strict=True)
    ]
    taus, distances = distances_of(problem, coarse_rows, 101)
    coarse = []
    for i, (K, rows_c, d) in enumerate(zip(fine_K, coarse_rows, distances, strict=True)):
        tau, worst = monotone_fit(taus, d)
        coarse.append((worst, i, K, rows_c, tau))
    coarse.sort(key=lambda c: c[0])  # the largest error before any QP: FK only
    screened = []
    late = False
    for _, i, K, rows_c, tau in coarse[: opts.prescreen]:
        if screened and time.perf_counter() >= deadline:
            late = True
            break
        sqp = Sqp(problem, q0, rows_c, opts, step_scale=K / len(rows_c), tau=tau)
        sqp.run(opts.screen_iterations, deadline)
        solves += sqp.solves
        screened.append((sqp.worst, i, K, sqp))
    screened.sort(key=lambda s: s[0])
    best: OptimizedPath | None = None
    for _, i, K, coarse in screened[: opts.keep]:
        if best is not None and time.perf_counter() >= deadline:
            late = True
            break
        fine = Sqp(problem, q0, upsample(coarse.best_rows, K), opts)
        fine.warm_start(coarse)
        fine.run(opts.iterations, deadline)
        solves += fine.solves
        result = finish(problem, q0, fine.best_rows, i, paths[i][-1])
        if result is None:
            continue
        if best is None or (result.reached, -result.deviation) > (best.reached, -best.deviation):
            best = result
    if best is None:
        return None
    if separate_deviations:
        best = with_screw_deviation(problem, best)
    late = late or time.perf_counter() >= deadline
    return best._replace(qp_solves=solves, out_of_time=late)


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
    deadline: float = math.inf,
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
        deadline: No pass starts after it, and the pass stops at it (:func:`optimize_path`).

    Returns:
        The path kept, its ``deviation_position`` and ``deviation_orientation`` set, its
        ``qp_solves`` those of both passes.
    """
    first = with_screw_deviation(problem, first)
    if first.deviation_position <= 2.0 * problem.position_tolerance:
        return first  # on the screw in position: nothing to gain
    if time.perf_counter() >= deadline:
        return first._replace(out_of_time=True)
    low = problem._replace(orientation_weight=POSITION_PASS_WEIGHT)
    second = optimize_path(low, q_start, [*initial, first.rows], options, deadline=deadline)
    if second is None:
        return first
    solves = first.qp_solves + second.qp_solves
    late = first.out_of_time or second.out_of_time
    c2 = combined_deviation(problem, second.rows, ORIENTATION_WEIGHT)
    p1, p2, c1 = first.deviation_position, second.deviation_position, first.deviation
    allowed = min(c1 + min(p1 - p2, POSITION_PASS_SLACK * c1), ceiling)
    if second.reached and p2 < p1 and c2 <= allowed:
        return second._replace(deviation=c2, qp_solves=solves, out_of_time=late)
    return first._replace(qp_solves=solves, out_of_time=late)


def _waypoints(rows: NDArray, step: NDArray, minimum: int) -> int:
    """Rows K so that the path resampled to K rows moves at most 70% of ``step`` a row."""
    length = float(np.sum(np.max(np.abs(np.diff(rows, axis=0)) / step, axis=1)))
    return max(minimum, math.ceil(length / 0.7))


def resample(rows: NDArray, K: int) -> NDArray:
    """K rows after ``rows[0]`` at equal steps of the step-normalised arc length, (K, n)."""
    seg = np.max(np.abs(np.diff(rows, axis=0)), axis=1) if len(rows) > 1 else np.zeros(0)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0.0:
        return np.repeat(rows[-1:], K, axis=0)
    targets = np.linspace(0.0, s[-1], K + 1)[1:]
    return np.stack([np.interp(targets, s, rows[:, j]) for j in range(rows.shape[1])], axis=1)
