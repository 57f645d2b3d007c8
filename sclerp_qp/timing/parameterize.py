"""Time-optimal parameterisation of a planned joint path with toppra (TOPP-RA).

:func:`time_parameterize` turns the rows of a plan into a :class:`Trajectory` that keeps every
joint's velocity and acceleration limit. The path is the rows' polyline, simplified and with its
corners blended (:class:`~sclerp_qp.timing.path.BlendedPath`), split where it turns back (the
motion stops there). toppra's reachability analysis (Pham & Pham, 2018) gives the fastest path
speed ``ṡ`` at each gridpoint under ``|q' ṡ| ≤ v`` and ``|q' s̈ + q'' ṡ²| ≤ a`` per joint, with a
constant path acceleration between gridpoints (``ParametrizeConstAccel``'s scheme, evaluated here
exactly on the pieces). A part shorter than :data:`MIN_TOPPRA_LENGTH`, where toppra's grid is
ill-conditioned, is a straight line (no corner survives the simplification there) and is timed
exactly: the bang-bang motion along it, in the same constant-acceleration form. The result is then
*checked*: velocity and acceleration are evaluated on
every interval, and where a joint exceeds its limit (toppra constrains gridpoints, not what lies
between them) its limit is tightened by the overshoot and the path solved again; after
:data:`MAX_RESOLVES` tries the motion is slowed uniformly (time × k: velocity / k, acceleration
/ k²), which keeps both limits exactly.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from itertools import pairwise

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint
from numpy.typing import ArrayLike, NDArray

from .._checks import check_fraction, check_int, check_positive
from ..errors import InvalidPathError, TimingError
from ..planning.cartesian.result import PathResult
from ..planning.result import PlanResult
from ..robot.kinematic import check_kinematic
from .path import BlendedPath, polyline_distance, simplify
from .trajectory import Profile, Trajectory

PATH_TOLERANCE = 2e-3
"""Default largest joint-space distance (rad or m) of the timed motion from the rows' polyline:
:data:`SIMPLIFY_SHARE` of it for dropping rows (simplification), the rest for rounding corners."""

SIMPLIFY_SHARE = 0.5
"""The part of the path tolerance spent on dropping rows."""

INTERVALS = 200
"""toppra grid intervals along the whole path (plus the piece boundaries), shared among its
stop-to-stop parts by length, at least :data:`MIN_INTERVALS` each."""

MIN_INTERVALS = 16

MAX_INTERVALS = 20_000
"""The most toppra grid intervals a call may ask for: toppra's time grows with them (about 3 s
for 20 000 on a Baxter path here), and past a few hundred the duration changes by under 0.1%."""

MIN_TOPPRA_LENGTH = 1e-6
"""A stop-to-stop part shorter than this (rad or m, joint space) is timed exactly as a straight
line instead of by toppra, whose grid fails below about 1e-9."""

MAX_ROW = 1e6
"""The largest joint value (rad or m) a timed row may hold: no arm's limits reach it (a robot's
lie within ±1e4), and beyond it the path's length overflows toppra's arithmetic."""

MIN_SCALE = 1e-6
"""The smallest ``velocity_scale`` and ``acceleration_scale``: a millionth of the limits (a
subnormal scale, ~1e-313, leaves toppra no speed to work with)."""

TIMED_ROBOT = ("n", "names", "lower", "upper", "velocity_limits", "acceleration_limits")
"""What :func:`time_parameterize` needs of a robot."""

MAX_RESOLVES = 3
"""How often the limits are tightened and toppra run again before the motion is slowed."""

LIMIT_TOLERANCE = 1e-6
"""Relative excess over a limit that the check accepts (numerical noise)."""

TURN_BACK = 0.0
"""The motion stops at a corner where the cosine of the turning angle is below this (> 90°)."""


def time_parameterize(
    robot,
    path: PlanResult | PathResult | Sequence[PlanResult] | ArrayLike,
    velocity_scale: float = 1.0,
    acceleration_scale: float = 1.0,
    *,
    path_tolerance: float = PATH_TOLERANCE,
    intervals: int = INTERVALS,
) -> Trajectory:
    """A near time-optimal trajectory along ``path`` within the robot's joint limits.

    Args:
        robot: The :class:`~sclerp_qp.Robot` (its ``velocity_limits`` and
            ``acceleration_limits``).
        path: A :class:`PlanResult`, a list of them (a ``plan_sequence``: one trajectory through
            all moves, each starting where the last ended), a
            :class:`~sclerp_qp.PathResult` (one trajectory through all its rows: it moves
            through the waypoints, at rest only where the rows turn back), or an (N, n) array of
            rows.
        velocity_scale: Fraction of the velocity limits to use, in (0, 1].
        acceleration_scale: Fraction of the acceleration limits to use, in (0, 1].
        path_tolerance: Largest distance (rad or m, joint space) of the motion from the polyline
            of the rows.
        intervals: toppra grid intervals along the whole path (besides the piece boundaries),
            shared among its stop-to-stop parts by length; 2 to :data:`MAX_INTERVALS`.

    Returns:
        The :class:`Trajectory`; its ``warning`` says when rows lie outside the joint limits.

    Raises:
        InvalidInputError: A robot without joint limits, a scale outside (0, 1], a tolerance
            that is not a positive number, ``intervals`` not an integer in [2,
            :data:`MAX_INTERVALS`] (all checked before any work).
        InvalidPathError: An empty path, rows of the wrong width, NaN or inf or beyond
            :data:`MAX_ROW`, moves that do not join up.
        TimingError: toppra fails on the path (a numerical failure).
    """
    t_start = time.perf_counter()
    check_kinematic(robot, TIMED_ROBOT, "time a path")
    vs = check_scale(velocity_scale, "velocity_scale", "velocity")
    acs = check_scale(acceleration_scale, "acceleration_scale", "acceleration")
    path_tolerance = check_positive(path_tolerance, "path_tolerance", " (rad or m)")
    intervals = check_int(intervals, "intervals", minimum=2, maximum=MAX_INTERVALS)
    rows = joint_rows(robot, path)
    vlim = np.asarray(robot.velocity_limits, dtype=float) * vs
    alim = np.asarray(robot.acceleration_limits, dtype=float) * acs
    warning = limit_warning(robot, rows)
    bound = bang_bang_time(rows, vlim, alim)

    # Distinct consecutive rows; every row keeps the index of its distinct row.
    step = np.linalg.norm(np.diff(rows, axis=0), axis=1)
    fresh = np.concatenate([[True], step > 0.0])
    distinct = rows[fresh]
    of_row = np.cumsum(fresh) - 1
    names = tuple(robot.names)
    if len(distinct) == 1:
        zeros = np.zeros_like(rows)
        return Trajectory(
            np.zeros(len(rows)), rows.copy(), zeros, zeros.copy(), 0.0, names, vlim, alim,
            bound, 0.0, (), time.perf_counter() - t_start, 0, warning,
        )  # fmt: skip

    kept = simplify(distinct, SIMPLIFY_SHARE * path_tolerance)
    W = distinct[kept]
    u = np.diff(W, axis=0)
    u /= np.linalg.norm(u, axis=1)[:, None]
    turns = [i for i in range(1, len(W) - 1) if float(u[i - 1] @ u[i]) < TURN_BACK]
    ends = [0, *turns, len(W) - 1]

    segment = np.clip(
        np.searchsorted(kept, np.arange(len(distinct)), side="right") - 1, 0, len(W) - 2
    )
    t_distinct = np.empty(len(distinct))
    profiles, stops, samples = [], [], []
    offset, resolves = 0.0, 0
    total = float(np.linalg.norm(np.diff(W, axis=0), axis=1).sum())
    for lo, hi in pairwise(ends):
        part = BlendedPath(W[lo : hi + 1], (1.0 - SIMPLIFY_SHARE) * path_tolerance)
        share = max(MIN_INTERVALS, round(intervals * part.length / total))
        if part.length < MIN_TOPPRA_LENGTH:
            grid, sd, k, tries = (*_line_bang_bang(part, vlim, alim), 1.0, 0)
        else:
            grid, sd, k, tries = _solve(part, vlim, alim, share)
        resolves += tries
        profile = _profile(part, grid, sd).scaled(k)
        mine = (segment >= lo) & (segment < hi)
        s_rows = part.project(distinct[mine], segment[mine] - lo)
        t_distinct[mine] = offset + k * _time_at(grid, sd, s_rows)
        profiles.append(Profile(profile.t0 + offset, *_fields(profile)[1:]))
        mid = np.concatenate([grid, (grid[:-1] + grid[1:]) / 2])
        samples.append(part(mid))
        offset += profile.duration
        stops.append(offset)
    t_distinct[0], t_distinct[-1] = 0.0, offset
    t_rows = np.maximum.accumulate(t_distinct[of_row])
    whole = Profile(*(np.concatenate(x) for x in zip(*map(_fields, profiles), strict=True)))
    q, qd, qdd = whole.evaluate(t_rows)
    q[0], q[-1] = rows[0], rows[-1]
    qd[0], qd[-1] = 0.0, 0.0
    deviation = float(polyline_distance(np.vstack(samples), distinct).max())
    return Trajectory(
        t=t_rows,
        q=q,
        qd=qd,
        qdd=qdd,
        duration=whole.duration,
        names=names,
        velocity_limits=vlim,
        acceleration_limits=alim,
        lower_bound=bound,
        max_path_deviation=deviation,
        stops=tuple(stops[:-1]),
        solve_seconds=time.perf_counter() - t_start,
        resolves=resolves,
        warning=warning,
        profile=whole,
    )


def check_scale(value: object, name: str, limits: str) -> float:
    """A velocity or acceleration scale: a number in [:data:`MIN_SCALE`, 1].

    Raises:
        InvalidInputError: Naming ``name`` (e.g. ``"velocity_scale (--velocity-scale)"``).
    """
    return check_fraction(value, name, f" (a fraction of the {limits} limits)", MIN_SCALE)


def bang_bang_time(
    rows: ArrayLike, velocity_limits: ArrayLike, acceleration_limits: ArrayLike
) -> float:
    """The rest-to-rest bang-bang time of the slowest joint over its total travel (s).

    Joint j travels ``D = Σ |Δq_j|``; at best it accelerates at ``a`` to ``v`` and brakes:
    ``T = D / v + v / a`` when ``D ≥ v² / a``, else ``T = 2 √(D / a)``. No motion through the
    rows within the limits is faster than the largest T.
    """
    q = np.asarray(rows, dtype=float)
    v = np.asarray(velocity_limits, dtype=float)
    a = np.asarray(acceleration_limits, dtype=float)
    travel = np.abs(np.diff(q, axis=0)).sum(axis=0) if len(q) > 1 else np.zeros(q.shape[1])
    cruise = travel >= v**2 / a
    times = np.where(cruise, travel / v + v / a, 2.0 * np.sqrt(travel / a))
    return float(times.max())


def joint_rows(robot, path) -> NDArray[np.float64]:
    """The (N, n) rows of a PlanResult or PathResult, a list of PlanResults, or an array,
    checked.

    Raises:
        InvalidPathError: See :func:`time_parameterize`.
    """
    n = robot.n
    if isinstance(path, (PlanResult, PathResult)):
        rows = np.asarray(path.q, dtype=float)
    elif isinstance(path, Sequence) and path and all(isinstance(p, PlanResult) for p in path):
        parts = [np.asarray(p.q, dtype=float) for p in path]
        for i, (prev, nxt) in enumerate(pairwise(parts), start=2):
            if prev.shape[1:] == nxt.shape[1:] == (n,) and len(prev) and len(nxt):
                gap = float(np.abs(nxt[0] - prev[-1]).max())
                if gap > 1e-9:
                    raise InvalidPathError(
                        f"move {i} starts {gap:.3g} away from where move {i - 1} ends; a "
                        "sequence must join up (as plan_sequence's moves do)"
                    )
        rows = np.vstack([parts[0], *(p[1:] for p in parts[1:])]) if _same(parts, n) else None
        if rows is None:
            raise InvalidPathError(f"every move's q must be (N, {n}) for this {n}-joint robot")
    else:
        try:
            rows = np.asarray(path, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidPathError(
                "path must be a PlanResult, a list of PlanResults or an (N, n) array of joint "
                f"rows, got {type(path).__name__}"
            ) from exc
    if rows.size == 0:
        raise InvalidPathError("the path is empty; give at least one row")
    if rows.ndim != 2 or rows.shape[1] != n:
        raise InvalidPathError(
            f"path must be (N, {n}) joint rows of this robot ({', '.join(robot.names)}), "
            f"got shape {rows.shape}"
        )
    bad = ~np.isfinite(rows)
    if bad.any():
        r, j = np.argwhere(bad)[0]
        raise InvalidPathError(
            f"row {r} of the path has a non-finite {robot.names[j]}: {rows[r, j]}"
        )
    far = np.abs(rows) > MAX_ROW
    if far.any():
        r, j = np.argwhere(far)[0]
        raise InvalidPathError(
            f"row {r} of the path has {robot.names[j]} = {rows[r, j]:.4g}, beyond ±{MAX_ROW:g} "
            "(rad or m): no joint value of an arm"
        )
    return rows


def _same(parts: list[NDArray], n: int) -> bool:
    return all(p.ndim == 2 and p.shape[1] == n and len(p) for p in parts)


def limit_warning(robot, rows: NDArray) -> str:
    """Empty when every row is inside the joint limits, else which joints leave them, how far,
    and at which row (the worst)."""
    over = np.maximum(robot.lower - rows, 0.0) + np.maximum(rows - robot.upper, 0.0)
    if not over.any():
        return ""
    worst = over.max(axis=0)
    parts = []
    for j in np.flatnonzero(worst):
        r = int(np.argmax(over[:, j]))
        parts.append(
            f"{robot.names[j]} reaches {rows[r, j]:.4g} at row {r} "
            f"(limits {robot.lower[j]:.4g} … {robot.upper[j]:.4g})"
        )
    return "rows outside the joint limits, timed as given: " + "; ".join(parts)


def _fields(p: Profile) -> tuple[NDArray, ...]:
    return p.t0, p.dt, p.sigma0, p.sd0, p.u, p.coeffs


def _toppra(path: BlendedPath, grid: NDArray, vlim: NDArray, alim: NDArray) -> NDArray:
    constraints = [
        toppra.constraint.JointVelocityConstraint(np.column_stack([-vlim, vlim])),
        toppra.constraint.JointAccelerationConstraint(np.column_stack([-alim, alim])),
    ]
    algo = toppra.algorithm.TOPPRA(
        constraints, path, gridpoints=grid, solver_wrapper="seidel",
        parametrizer="ParametrizeConstAccel",
    )  # fmt: skip
    _, sd, _ = algo.compute_parameterization(0.0, 0.0)
    where = f"a {path.length:.4g}-long path part ({len(grid) - 1} grid intervals)"
    if sd is None:
        raise TimingError(
            f"toppra found no parameterisation of {where}: {algo.problem_data.return_code}"
        )
    stalled = np.flatnonzero(~np.isfinite(sd[1:-1]) | (sd[1:-1] <= 0.0))
    if stalled.size:
        i = int(stalled[0]) + 1
        raise TimingError(
            f"toppra's parameterisation of {where} stops inside it: the path speed is "
            f"{sd[i]:.3g} at gridpoint {i} (s = {grid[i]:.4g})"
        )
    sd = sd.copy()
    sd[0] = sd[-1] = 0.0
    return sd


def _solve(path: BlendedPath, vlim: NDArray, alim: NDArray, intervals: int):
    """toppra, checked: ``(grid, sd, k, tries)``, the motion to be slowed by the factor k."""
    grid = path.gridpoints(intervals)
    v, a = vlim.copy(), alim.copy()
    for tries in range(MAX_RESOLVES + 1):
        sd = _toppra(path, grid, v, a)
        vmax, amax = _profile(path, grid, sd).extremes()
        rv, ra = vmax / vlim, amax / alim
        if rv.max() <= 1.0 + LIMIT_TOLERANCE and ra.max() <= 1.0 + LIMIT_TOLERANCE:
            return grid, sd, 1.0, tries
        v = v * np.minimum(1.0, 1.0 / rv)
        a = a * np.minimum(1.0, 1.0 / ra)
    return grid, sd, max(1.0, rv.max(), math.sqrt(ra.max())) * (1.0 + 1e-9), tries


def _line_bang_bang(
    path: BlendedPath, vlim: NDArray, alim: NDArray
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The time-optimal rest-to-rest motion along a straight part, as ``(grid, sd)``.

    Along the unit direction ``u`` the path speed is bounded by ``V = min_j v_j / |u_j|`` and
    the path acceleration by ``A = min_j a_j / |u_j|``: full acceleration, a cruise at ``V`` if
    the length ``L >= V² / A``, full braking. Between the gridpoints the path acceleration is
    constant, as in toppra's solution.
    """
    u = np.abs(path.coeffs[0, 1])
    moving = u > 0.0
    V = float(np.min(vlim[moving] / u[moving]))
    A = float(np.min(alim[moving] / u[moving]))
    L = path.length
    ramp = V * V / (2.0 * A)
    if 2.0 * ramp >= L:
        return np.array([0.0, L / 2.0, L]), np.array([0.0, math.sqrt(A * L), 0.0])
    return np.array([0.0, ramp, L - ramp, L]), np.array([0.0, V, V, 0.0])


def _profile(path: BlendedPath, grid: NDArray, sd: NDArray) -> Profile:
    h = np.diff(grid)
    dt = 2.0 * h / (sd[:-1] + sd[1:])
    u = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * h)
    k = path.interval_pieces(grid)
    t0 = np.concatenate([[0.0], np.cumsum(dt)[:-1]])
    return Profile(t0, dt, grid[:-1] - path.starts[k], sd[:-1], u, path.coeffs[k])


def _time_at(grid: NDArray, sd: NDArray, s: NDArray) -> NDArray[np.float64]:
    """The time at which the motion of :func:`_profile` passes each path parameter ``s``."""
    h = np.diff(grid)
    dt = 2.0 * h / (sd[:-1] + sd[1:])
    t0 = np.concatenate([[0.0], np.cumsum(dt)])
    i = np.clip(np.searchsorted(grid, s, side="right") - 1, 0, len(h) - 1)
    ds = np.clip(s - grid[i], 0.0, h[i])
    u = (sd[i + 1] ** 2 - sd[i] ** 2) / (2.0 * h[i])
    root = np.sqrt(np.maximum(sd[i] ** 2 + 2.0 * u * ds, 0.0))
    denom = sd[i] + root
    tau = np.divide(2.0 * ds, denom, out=np.zeros_like(ds), where=denom > 0.0)
    return t0[i] + tau
