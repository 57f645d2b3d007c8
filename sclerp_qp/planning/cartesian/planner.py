"""``plan_path``: plan many waypoints as one path, over the arm's IK branches.

A Cartesian path is N waypoint poses the end effector must pass through in order, consecutive
ones joined by their ScLERP segments. :func:`plan_path` commits to one IK branch for the whole
path (:mod:`.search`: key waypoints' solutions spread along their self-motions, a layered graph
of moves within ``max_waypoint_step``, the shortest path, a whole-path refinement that keeps the
waypoint steps, the limits and the clearance), puts rows between waypoints along their segments
(:mod:`.rows`, the row QP on mink) and recomputes every figure by forward kinematics. Where no
path is found, the result names the first waypoint that fails and why (:class:`.PathFailure`).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..._checks import as_transforms, check_real
from ...errors import (
    InvalidConfigurationError,
    InvalidInputError,
    InvalidRobotError,
    UnknownChoiceError,
)
from ...geometry.so3 import rotation_angle
from ...ik.collision import CLEARANCE_TOLERANCE, ObstacleAvoidance
from ...ik.collision_limit import CollisionLimit
from ...ik.row_qp import RowQP
from ...robot.obstacles import check_obstacles
from ...robot.poe import poe_chain
from ..context import Bounds
from ..evaluate import limit_violations
from ..options import PlanOptions
from ..planner import plan
from ..result import Status
from .clearance import BatchClearance
from .diagnosis import diagnose
from .result import FailureReason, PathFailure, PathResult
from .rows import segment_rows
from .search import Search, SearchSettings, search
from .waypoint_ik import Tolerances

MAX_WAYPOINT_STEP = math.radians(7.0)
"""Default largest change of a revolute joint between consecutive waypoints (rad): CppFlow's
mjac bound."""

PRISMATIC_WAYPOINT_STEP = 0.02
"""The largest change of a prismatic joint between consecutive waypoints (m): CppFlow's."""

SEARCH_TOLERANCE = 0.3
"""The search puts waypoints within this share of the tolerances (the rest is margin)."""

STEP_SHARE = 0.995
"""The search keeps every waypoint step within this share of ``max_waypoint_step``: strictly
below it, as CppFlow's mjac criterion has it."""

KEEP_MARGIN = 5e-4
"""The search keeps this much (m) beyond the clearance, so the rows' check has margin."""

_NOT_OPTIONS = ("tasks", "limits")


def plan_path(
    robot,
    poses: ArrayLike,
    q_start: ArrayLike | None = None,
    *,
    obstacles=(),
    clearance: float | None = None,
    max_waypoint_step: float | None = None,
    **plan_options: object,
) -> PathResult:
    """Plan one joint path through every waypoint of a Cartesian path.

    Args:
        robot: The robot (:class:`sclerp_qp.Robot`; its chain must have a product of
            exponentials, as every serial arm of revolute and prismatic joints does).
        poses: N world-frame end-effector poses ``T_world_ee``, a sequence of 4x4 transforms or
            an (N, 4, 4) array; consecutive ones are joined by ScLERP segments.
        q_start: None: the planner chooses the first waypoint's configuration among its IK
            solutions inside the limits (and clear), the one from which the whole path works
            best. Given: the path starts there with a screw move (:func:`~sclerp_qp.plan`) to
            ``poses[0]`` (none when it is there within the tolerances).
        obstacles: As in :func:`~sclerp_qp.plan`: primitives and static geom names.
        clearance: The distance kept from the obstacles and between the arm's links (m);
            None: :class:`~sclerp_qp.PlanOptions`' default, 0.01. Without obstacles the links
            are kept apart (clearance 0 between them).
        max_waypoint_step: The largest change of a revolute joint between consecutive
            waypoints' configurations (rad), a hard constraint like the per-row step; None: 7°
            (CppFlow's mjac). Prismatic joints may change by 2 cm.
        **plan_options: Fields of :class:`~sclerp_qp.PlanOptions`: the tolerances (every
            waypoint's), ``max_step`` (the per-row step), ``solver`` and ``weights`` (the row
            QP), ``ik_samples`` (random IK starts of the first and last waypoints), ``seed`` and,
            for the start move, the rest. ``tasks`` and ``limits`` are not taken.

    Returns:
        The rows and their account, every figure recomputed by forward kinematics; ``success``
        only if every waypoint is within the tolerances and every constraint holds.

    Raises:
        InvalidInputError: Bad poses, ``max_waypoint_step``, option or a robot without a PoE.
        InvalidConfigurationError: A ``q_start`` of the wrong length or outside the limits.
        UnknownChoiceError: An unknown option name, solver or obstacle name.
    """
    t0 = time.perf_counter()
    opts = _options(obstacles, clearance, plan_options)
    chain = poe_chain(robot)
    if chain is None:
        raise InvalidRobotError(
            "plan_path needs a serial arm whose kinematics are a product of exponentials "
            f"(revolute and prismatic joints of a MuJoCo model), got {robot!r}"
        )
    T = as_transforms(poses, "poses")
    T = T[None] if T.ndim == 2 else T
    step = _waypoint_steps(robot, max_waypoint_step)
    lower, upper = np.asarray(robot.lower, float), np.asarray(robot.upper, float)
    # the links always keep apart; with obstacles, the clearance from them and from each other
    kept = opts.clearance if opts.obstacles else 0.0
    avoid = ObstacleAvoidance(
        robot, check_obstacles(opts.obstacles), kept, safety=opts.safety_margin
    )
    avoid = avoid if avoid.pairs else None
    clear = None if avoid is None else BatchClearance(avoid, chain)
    tol = (opts.position_tolerance, opts.orientation_tolerance)
    start = q_first = None
    if q_start is not None:
        q_first = _check_start(robot, q_start)
        dp, dw = _errors(robot.fk(q_first)[None], T[:1])
        if not (dp[0] <= tol[0] and dw[0] <= tol[1]):
            start = plan(robot, q_first, T[0], **_start_options(opts))
            q_first = start.q_final
    keep = kept + KEEP_MARGIN if clear is not None else 0.0
    settings = SearchSettings(
        step=STEP_SHARE * step,
        clearance=keep,
        tolerances=Tolerances(SEARCH_TOLERANCE * tol[0], SEARCH_TOLERANCE * tol[1]),
        starts=max(opts.ik_samples, 4),
    )
    rng = np.random.default_rng(opts.seed)
    found = search(robot, chain, T, settings, rng, clear, q_first)
    W = np.clip(found.q, lower, upper)
    if q_first is not None:
        W[0] = q_first
    rows, index, dev = _rows(robot, opts, avoid, W, T)
    failure = _failure(robot, chain, T, found, settings, rng, clear, start, step)
    return _result(robot, opts, kept, T, rows, index, dev, step, clear, failure, start, t0)


# --- input --------------------------------------------------------------------------------------


def _options(obstacles: object, clearance: float | None, options: dict) -> PlanOptions:
    fields = PlanOptions.__dataclass_fields__
    for name in options:
        if name not in fields or name in ("obstacles", "clearance"):
            raise UnknownChoiceError(
                "option", name, [f for f in fields if f not in ("obstacles", "clearance")]
            )
    for name in _NOT_OPTIONS:
        if options.get(name):
            raise InvalidInputError(
                f"plan_path does not take {name} (the waypoint search could not keep them); "
                "plan the moves with sq.plan_sequence instead"
            )
    extra = {"obstacles": tuple(obstacles) if obstacles else ()}
    if clearance is not None:
        extra["clearance"] = clearance
    return replace(PlanOptions(), **options, **extra).validated()


def _start_options(opts: PlanOptions) -> dict:
    return {name: getattr(opts, name) for name in PlanOptions.__dataclass_fields__}


def _waypoint_steps(robot, max_waypoint_step: float | None) -> NDArray:
    """(n,) each joint's largest change between consecutive waypoints."""
    value = MAX_WAYPOINT_STEP if max_waypoint_step is None else max_waypoint_step
    value = check_real(value, "max_waypoint_step")
    if not (0.0 < value <= math.pi):
        raise InvalidInputError(
            f"max_waypoint_step must be in (0, pi] rad, got {max_waypoint_step!r}"
        )
    prismatic = np.array([t == "prismatic" for t in robot.joint_types])
    return np.where(prismatic, PRISMATIC_WAYPOINT_STEP, value)


def _check_start(robot, q_start: ArrayLike) -> NDArray:
    q = robot.check_q(q_start, "q_start")
    excess = robot.limit_violation(q)
    if excess.max() > 0.0:
        j = int(np.argmax(excess))
        raise InvalidConfigurationError(
            f"q_start[{j}] (joint {robot.names[j]!r}) = {q[j]:.6g} is outside its limits "
            f"[{robot.lower[j]:.6g}, {robot.upper[j]:.6g}] by {excess[j]:.3g}"
        )
    return q


# --- rows ---------------------------------------------------------------------------------------


def _rows(
    robot, opts: PlanOptions, avoid: ObstacleAvoidance | None, W: NDArray, T: NDArray
) -> tuple[NDArray, NDArray, tuple[float, float]]:
    """Every row: the waypoints' configurations ``W`` and the rows between them; the waypoints'
    row indices; the largest deviation of a row between waypoints from its segment target."""
    limits = [CollisionLimit(robot, avoid)] if avoid is not None else []
    row = RowQP(robot, opts.weights, opts.solver, (), limits)
    bounds = Bounds.of(robot, opts.max_step)
    tol = (opts.position_tolerance, opts.orientation_tolerance)
    rows, index = [W[0]], [0]
    dev_p, dev_w = 0.0, 0.0
    for i in range(len(W) - 1):
        seg = segment_rows(
            row, W[i], W[i + 1], T[i], T[i + 1], bounds.step, bounds.lower, bounds.upper, tol
        )
        rows.extend(seg.q)
        dev_p = max(dev_p, float(seg.position.max(initial=0.0)))
        dev_w = max(dev_w, float(seg.orientation.max(initial=0.0)))
        rows.append(W[i + 1])
        index.append(len(rows) - 1)
    return np.array(rows), np.array(index, dtype=np.intp), (dev_p, dev_w)


def _failure(
    robot, chain, T, found: Search, settings, rng, clear, start, step
) -> PathFailure | None:
    if start is not None and not start.success:
        return PathFailure(
            0,
            FailureReason.START,
            f"the screw move from q_start to waypoint 0 failed ({start.status}): {start.message}",
        )
    bad = found.failing(settings.clearance)
    if not bad.any():
        return None
    return diagnose(robot, chain, T, found, int(np.flatnonzero(bad)[0]), settings, rng, clear)


# --- the result ---------------------------------------------------------------------------------


def _errors(P: NDArray, targets: NDArray) -> tuple[NDArray, NDArray]:
    """Position (m) and orientation (rad) errors of the poses ``P`` from ``targets``."""
    dp = np.linalg.norm(P[:, :3, 3] - targets[:, :3, 3], axis=1)
    dw = rotation_angle(np.swapaxes(P[:, :3, :3], 1, 2) @ targets[:, :3, :3])
    return dp, dw


def _result(robot, opts, kept, T, rows, index, dev, step, clear, failure, start, t0) -> PathResult:
    rows = np.clip(rows, robot.lower, robot.upper)
    if start is not None:
        rows = np.vstack([start.q[:-1], rows])
        index = index + len(start.q) - 1
    poses = np.array([robot.kinematics(q)[0] for q in rows])  # MuJoCo's FK
    dp, dw = _errors(poses[index], T)
    Wq = rows[index]
    revolute = np.array([t == "revolute" for t in robot.joint_types])
    moves = np.abs(np.diff(Wq, axis=0))
    steps = moves[:, revolute].max(axis=1, initial=0.0)
    prismatic = moves[:, ~revolute].max(axis=1, initial=0.0)
    over = (moves / step).max(axis=1, initial=0.0) > 1.0 + 1e-9
    violations = limit_violations(rows, robot.lower, robot.upper, robot.names)
    max_joint_step = float(np.abs(np.diff(rows, axis=0)).max(initial=0.0))
    obstacle = self_ = None
    worst_row = np.zeros(len(rows))
    if clear is not None:
        d = clear.distances(rows)
        split = len(clear.obstacle_names)
        obstacle = _closest(d[:, :split], clear.obstacle_names)
        self_ = _closest(d[:, split:], clear.self_names)
        worst_row = d.min(axis=1, initial=np.inf)
    reached = (dp <= opts.position_tolerance) & (dw <= opts.orientation_tolerance)
    limit = kept - CLEARANCE_TOLERANCE
    clear_ok = all(c is None or c[0] >= limit for c in (obstacle, self_))
    if failure is None and not clear_ok:
        row = int(np.flatnonzero(worst_row < limit)[0])
        failure = PathFailure(
            int(np.searchsorted(index, row)),
            FailureReason.ROWS,
            f"row {row} comes within the clearance {kept * 1e3:.1f} mm",
        )
    ok = (
        failure is None
        and reached.all()
        and not over.any()
        and not violations
        and max_joint_step <= opts.max_step + 1e-12
        and clear_ok
    )
    status = Status.REACHED if ok else _status(failure, start)
    message = _message(ok, failure, dp, dw, steps, len(T))
    beyond = _beyond_bound(dev, opts.max_deviation)
    if ok and beyond:  # every waypoint reached and every constraint kept, the rows too far off
        ok, status, message = False, Status.DEVIATION_EXCEEDED, f"{beyond}; {message}"
    return PathResult(
        q=rows,
        poses=poses,
        waypoints=T,
        waypoint_index=index,
        status=status,
        success=ok,
        message=message,
        position_errors=dp,
        orientation_errors=dw,
        waypoint_steps=steps,
        prismatic_steps=prismatic,
        max_waypoint_step=float(step[revolute].max(initial=MAX_WAYPOINT_STEP)),
        max_joint_step=max_joint_step,
        max_limit_violation=max((v.amount for v in violations), default=0.0),
        violations=violations,
        max_deviation_position=dev[0],
        max_deviation_orientation=dev[1],
        min_clearance=None if obstacle is None else obstacle[0],
        closest_pair=None if obstacle is None else obstacle[1],
        min_self_clearance=None if self_ is None else self_[0],
        closest_self_pair=None if self_ is None else self_[1],
        clearance=kept,
        failure=failure,
        start=start,
        seconds=time.perf_counter() - t0,
    )


def _closest(d: NDArray, names: tuple) -> tuple[float, tuple[str, str]] | None:
    """The smallest distance of ``d`` (rows x pairs) and its pair, or None without pairs."""
    if d.shape[1] == 0:
        return None
    k = np.unravel_index(int(np.argmin(d)), d.shape)
    return float(d[k]), names[k[1]]


def _beyond_bound(dev: tuple[float, float], bound: tuple[float, float] | None) -> str:
    """Why the rows between waypoints are beyond ``PlanOptions.max_deviation``, or ""."""
    if bound is None or (dev[0] <= bound[0] and dev[1] <= bound[1]):
        return ""
    return (
        f"the rows between waypoints leave their segments by {dev[0] * 1e3:.2f} mm and "
        f"{dev[1]:.3f} rad, beyond max_deviation = ({bound[0] * 1e3:.2f} mm, {bound[1]:.3f} rad)"
    )


def _status(failure: PathFailure | None, start) -> Status:
    if failure is None:
        return Status.STUCK
    return {
        FailureReason.START: start.status if start is not None else Status.STUCK,
        FailureReason.UNREACHABLE: Status.UNREACHABLE,
        FailureReason.COLLIDES: Status.BLOCKED,
        FailureReason.ROWS: Status.BLOCKED,
        FailureReason.RECONFIGURATION: Status.STUCK,
    }[failure.reason]


def _message(ok: bool, failure, dp, dw, steps, N: int) -> str:
    figures = (
        f"{N} waypoints, largest errors {dp.max() * 1e3:.3g} mm and "
        f"{math.degrees(float(dw.max())):.3g} deg, largest waypoint step "
        f"{math.degrees(float(steps.max(initial=0.0))):.3g} deg"
    )
    if ok:
        return f"every waypoint reached: {figures}"
    if failure is not None:
        return f"waypoint {failure.waypoint} fails ({failure.reason}): {failure.message}; {figures}"
    return f"the path does not keep its constraints: {figures}"
