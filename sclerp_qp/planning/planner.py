"""Plan a joint path along the screw motion to a goal pose: the seed's ``pinv`` and the ``qp``.

``pinv`` (:mod:`.pinv`) is the seed paper's iteration: the next pose on the screw from the
*current* pose and ``q(t+1) = q(t) + beta B(q) (gamma(t+1) - gamma(t))`` with ``B = J_s^+ J_2``.
Joint limits are checked along the path and flagged, not enforced.

``qp`` follows the fixed screw ``T(tau) = sclerp(T_start, T_goal, tau)`` with the tracker
(:mod:`.tracker`): one differential-IK QP per iteration, joint limits and per-row step bounds as
hard constraints. When the limits block the screw, a multi-start IK finds goal configurations
inside the limits and the repairs of ``PlanOptions.repairs`` (:mod:`.repairs`) are tried in
order; the reached path closest to the screw is kept, and the first that lies on it ends the
search. When no configuration inside the limits was found that reaches the goal, the status is
``unreachable``: the path follows the screw as far as it can, then (without obstacles or user
limits) moves in joint space to the closest configuration found, and the message says what was
shown.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import as_transform
from ..errors import InvalidConfigurationError, InvalidInputError, UnknownChoiceError
from ..geometry.screw import ScrewMotion
from ..ik.collision import ObstacleAvoidance, blocked_message
from ..ik.multistart import GoalSearch, find_goal_configurations, pose_ik
from ..robot.kinematic import Kinematic, check_kinematic
from ..robot.obstacles import check_obstacles
from .context import PLAN_BUDGET, BudgetExhausted, Draft, PlanContext
from .diagnostics import Diagnosis, diagnose
from .evaluate import evaluate_path
from .joint_line import joint_line
from .options import PlanOptions, Progress, ProgressCallback, check_progress
from .pinv import plan_pinv
from .repairs import REPAIRS, RepairProblem, select
from .result import PlanResult, Repair, Status
from .tracker import Track, track

METHODS = ("qp", "pinv")


def plan(
    robot: Kinematic,
    q_start: ArrayLike,
    T_goal: ArrayLike,
    method: str = "qp",
    *,
    progress: ProgressCallback | None = None,
    **options: object,
) -> PlanResult:
    """Plan a joint path from ``q_start`` that moves the end effector along the screw to ``T_goal``.

    Args:
        robot: The robot (:class:`sclerp_qp.Robot`).
        q_start: The start configuration (n,), inside the joint limits.
        T_goal: The goal pose ``T_world_ee`` (4x4 rigid transform, metres).
        method: ``"qp"`` (default) or ``"pinv"``.
        progress: None, or a callable taking a :class:`Progress`, called at most once a percent
            of tau while ``qp`` tracks the screw (a progress bar). What it returns is ignored;
            what it raises propagates (e.g. ``KeyboardInterrupt`` to cancel).
        **options: Fields of :class:`PlanOptions`.

    Returns:
        The path and its account; every figure recomputed by forward kinematics.

    Raises:
        UnknownChoiceError: For an unknown method, solver, schedule or option name.
        InvalidInputError: For a bad option value or a ``progress`` that is not callable.
        InvalidConfigurationError: For a ``q_start`` of the wrong length, with NaN, or outside the
            limits (naming the joint and by how much).
        InvalidTransformError: For a ``T_goal`` that is not a rigid 4x4 transform.
    """
    opts = _options(method, options)
    check_progress(progress)
    q0 = _check_start(robot, q_start)
    return _plan(robot, q0, as_transform(T_goal, "T_goal"), method, opts, progress)


def plan_sequence(
    robot: Kinematic,
    q_start: ArrayLike,
    goals: Sequence[ArrayLike],
    method: str = "qp",
    *,
    progress: ProgressCallback | None = None,
    **options: object,
) -> list[PlanResult]:
    """Plan one segment per goal, each starting from the last row of the one before.

    A segment that fails does not stop the sequence: the next starts where it ended. (A ``pinv``
    segment may end outside the limits; the next one then starts there, as the seed's script does.)

    Args:
        robot, q_start, method, **options: As in :func:`plan`.
        goals: The goal poses, 4x4 each.
        progress: As in :func:`plan`, called after each goal too; its stages name the goal
            (``"goal 2/3"``, ``"goal 2/3: screw"``) and its fractions are of the whole sequence.

    Returns:
        One :class:`PlanResult` per goal, in order.
    """
    opts = _options(method, options)
    check_progress(progress)
    q = _check_start(robot, q_start)
    if (
        not isinstance(goals, (Sequence, np.ndarray))
        or isinstance(goals, str)
        or np.ndim(goals) == 2
    ):
        raise InvalidInputError(
            f"goals must be a sequence of 4x4 poses (for one goal use plan), got "
            f"{type(goals).__name__}"
        )
    if len(goals) == 0:
        raise InvalidInputError("goals must contain at least one pose")
    targets = [as_transform(T, f"goals[{i}]") for i, T in enumerate(goals)]
    results: list[PlanResult] = []
    total = len(targets)
    for k, T_goal in enumerate(targets):
        within = None
        if progress is not None:
            name = f"goal {k + 1}/{total}"

            def within(p: Progress, name: str = name, k: int = k) -> None:
                progress(Progress(f"{name}: {p.stage}", (k + p.fraction) / total))

        results.append(_plan(robot, q, T_goal, method, opts, within))
        q = results[-1].q_final
        if progress is not None:
            progress(Progress(f"goal {k + 1}/{total}", (k + 1) / total))
    return results


def _plan(
    robot: Kinematic,
    q0: NDArray,
    T_goal: NDArray,
    method: str,
    opts: PlanOptions,
    progress: ProgressCallback | None = None,
) -> PlanResult:
    t0 = time.perf_counter()
    avoid = None
    if opts.obstacles:
        avoid = ObstacleAvoidance(robot, check_obstacles(opts.obstacles), opts.clearance)
    if method == "pinv":
        outcome = plan_pinv(robot, q0, T_goal, opts)
    else:
        outcome = _plan_qp(PlanContext.of(robot, opts, avoid, progress), q0, T_goal)
        # Every row inside the limits exactly (the QP box and joint lines stay there up to an ulp).
        outcome.rows = list(np.clip(outcome.rows, robot.lower, robot.upper))
    return _result(robot, outcome, T_goal, method, opts, time.perf_counter() - t0, avoid)


# --- input ------------------------------------------------------------------------------------


def _options(method: str, options: dict) -> PlanOptions:
    if method not in METHODS:
        raise UnknownChoiceError("method", method, METHODS)
    valid = PlanOptions.__dataclass_fields__
    for name in options:
        if name not in valid:
            raise UnknownChoiceError("option", name, valid)
    return replace(PlanOptions(), **options).validated()


def _check_start(robot: Kinematic, q_start: ArrayLike) -> NDArray:
    check_kinematic(robot)
    q = robot.check_q(q_start, "q_start")
    below, above = robot.lower - q, q - robot.upper
    for j in range(robot.n):
        if below[j] > 0.0 or above[j] > 0.0:
            side, by = ("below", below[j]) if below[j] > 0.0 else ("above", above[j])
            raise InvalidConfigurationError(
                f"q_start[{j}] (joint {robot.names[j]!r}) = {q[j]:.6g} is {side} its limits "
                f"[{robot.lower[j]:.6g}, {robot.upper[j]:.6g}] by {by:.3g}"
            )
    return q


# --- qp: track the screw, repair where the limits block it -------------------------------------


def _plan_qp(ctx: PlanContext, q0: NDArray, T_goal: NDArray) -> Draft:
    """Track the screw from ``q0``; repair (see the module docstring) where the limits block it."""
    opts = ctx.opts
    T_start = ctx.robot.kinematics(q0)[0]
    first = track(ctx, q0, T_start, T_goal)
    iterations = first.iterations
    if first.done:
        return Draft(first.rows, iterations)
    note = f"the screw path is blocked at tau = {first.tau:.3f}"
    if not opts.repair or not opts.repairs:
        note += " (repair disabled)"
        return Draft(first.rows, iterations, note=note, exhausted=first.exhausted)
    spent = Draft(first.rows, PLAN_BUDGET * opts.max_iterations, exhausted=True)
    if first.exhausted and getattr(ctx.row, "exhausted", False):
        return spent
    try:
        return _repair(ctx, q0, T_start, T_goal, first, note)
    except BudgetExhausted:  # the plan's QP budget ran out inside a repair
        return spent


def _repair(
    ctx: PlanContext, q0: NDArray, T_start: NDArray, T_goal: NDArray, first: Track, note: str
) -> Draft:
    """Repair the blocked ``first`` track (see the module docstring)."""
    opts, iterations = ctx.opts, first.iterations

    q_stuck = first.rows[-1]
    search = find_goal_configurations(
        ctx.robot,
        T_goal,
        [q_stuck, q0],
        opts.ik_samples,
        np.random.default_rng(opts.seed),
        opts.position_tolerance,
        opts.orientation_tolerance,
        opts.solver,
        extra_seeds=first.rows[:: max(1, len(first.rows) // 8)],
    )
    solutions, closest = search.solutions, search.closest
    if not solutions:
        if ctx.guarded:
            return Draft(first.rows, iterations, note=note, search=search)
        line = joint_line(q_stuck, closest.q, ctx.bounds.step, opts.max_iterations)
        rows = first.rows + line[1:]
        return Draft(rows, iterations, Repair.JOINT_SPACE, note, search)
    solutions = [s for s in solutions if ctx.admissible(s.q)]
    if not solutions:
        note += "; every goal configuration found violates the extra constraints (obstacles)"
        return Draft(first.rows, iterations, note=note)

    solutions.sort(key=lambda s: float(np.abs(s.q - q0).max()))
    problem = RepairProblem(ctx, q0, T_start, T_goal, first, solutions)
    chosen = select(problem, [REPAIRS[name] for name in opts.repairs])
    iterations += chosen.iterations
    best = chosen.best
    if best is None:
        note += "; no repair reached the goal"
        return Draft(first.rows, iterations, note=note, exhausted=first.exhausted)
    best_note = _joined(note, best.note) if best.note else ""
    found = Diagnosis(None, None)
    if not chosen.on_screw and ctx.out_of_time:
        best_note = _joined(best_note or note, "the deviation was not diagnosed (time budget)")
    elif not chosen.on_screw:
        found = diagnose(
            ctx.robot,
            ScrewMotion.between(T_start, T_goal),
            np.array(best.rows),
            q0,
            ctx.bounds.lower,
            ctx.bounds.upper,
            np.random.default_rng(opts.seed),
            (opts.position_tolerance, opts.orientation_tolerance),
            opts.solver,
        )
        for sentence in found.sentences():
            best_note = _joined(best_note, sentence) if best_note else sentence
    return Draft(
        best.rows,
        iterations,
        best.repair,
        best_note,
        forced=found.forced,
        branch_exit=found.branch_exit,
    )


# --- the result -------------------------------------------------------------------------------


def _result(
    robot: Kinematic,
    out: Draft,
    T_goal: NDArray,
    method: str,
    opts: PlanOptions,
    seconds: float,
    avoid: ObstacleAvoidance | None = None,
) -> PlanResult:
    q = np.array(out.rows)
    T_start = robot.kinematics(q[0])[0]
    m = evaluate_path(robot, q, T_start, T_goal)
    note = out.note
    if m.reached(opts.position_tolerance, opts.orientation_tolerance):
        status = Status.JOINT_LIMITS_VIOLATED if m.violations else Status.REACHED
    elif out.diverged:
        status = Status.DIVERGED
    elif out.search is not None:
        status = Status.UNREACHABLE
        note = _unreachable_note(robot, T_goal, out.search, opts)
    elif out.exhausted:
        status = Status.MAX_ITERATIONS
        note = (
            f"the goal was not reached within the iteration budget (max_iterations = "
            f"{opts.max_iterations} QP solves a tracking attempt, {PLAN_BUDGET}x that a plan)"
            if method == "qp"
            else f"the goal was not reached within {opts.max_iterations} iterations"
        )
    else:
        status = Status.STUCK
    if m.violations:
        v = m.violations[0]
        note = _joined(
            f"joint {v.joint!r} leaves its limits from row {v.row} "
            f"(worst {v.value:.4g} at row {v.worst_row}, limit {v.bound:.4g})",
            note,
        )
    if m.max_joint_step > opts.max_step + 1e-12:
        note = _joined(
            f"a joint moves {m.max_joint_step:.3g} between two rows (max_step {opts.max_step})",
            note,
        )
    clear = None if avoid is None else avoid.path_clearance(q)
    reached = m.reached(opts.position_tolerance, opts.orientation_tolerance)
    blocked = None if clear is None else blocked_message(clear, opts.clearance, reached)
    inside = None if avoid is None else _goal_inside(avoid, T_goal, opts.clearance)
    if inside is not None and (blocked is not None or not reached):
        blocked = _joined(inside, blocked or "")  # the goal first, also where a path got there
    if blocked is not None:
        status, note = Status.BLOCKED, _joined(blocked, note)
    success = status is Status.REACHED and m.max_joint_step <= opts.max_step + 1e-12
    return PlanResult(
        q=q,
        poses=m.poses,
        T_start=T_start,
        T_goal=T_goal,
        method=method,
        status=status,
        success=success,
        final_position_error=m.final_position_error,
        final_orientation_error=m.final_orientation_error,
        max_limit_violation=m.max_limit_violation,
        violations=m.violations,
        max_deviation_position=m.max_deviation_position,
        max_deviation_orientation=m.max_deviation_orientation,
        max_joint_step=m.max_joint_step,
        iterations=out.iterations,
        seconds=seconds,
        repair=out.repair,
        message=note or str(status),
        min_clearance=None if clear is None else clear.minimum.distance,
        closest_pair=None if clear is None else clear.minimum[1:],
        screw_leaves_reach=out.forced,
        screw_branch_exit=out.branch_exit,
    )


def _goal_inside(avoid: ObstacleAvoidance, T_goal: NDArray, clearance: float) -> str | None:
    """Why the goal itself is blocked (its position inside or too near an obstacle), or None."""
    hit = avoid.containing(T_goal[:3, 3])
    if hit is None:
        return None
    where = (
        f"inside obstacle {hit.obstacle!r} ({-hit.distance * 1e3:.1f} mm deep)"
        if hit.distance < 0.0
        else f"within the clearance {clearance * 1e3:.1f} mm of obstacle {hit.obstacle!r} "
        f"({hit.distance * 1e3:.1f} mm)"
    )
    return f"obstacle {hit.obstacle!r} blocks the goal: the goal position itself is {where}"


def _joined(first: str, rest: str) -> str:
    """``first; rest``, or ``first`` alone when there is no rest."""
    return f"{first}; {rest}" if rest else first


def _unreachable_note(
    robot: Kinematic, T_goal: NDArray, search: GoalSearch, opts: PlanOptions
) -> str:
    closest = search.closest
    free = pose_ik(robot, T_goal, closest.q, within_limits=False, solver=opts.solver)
    base = (
        f"no configuration inside the limits that reaches the goal was found from "
        f"{search.starts} IK starts (escalated and polished); the closest is "
        f"{closest.position_error * 1e3:.1f} mm and {closest.orientation_error:.3f} rad away"
    )
    if free.reaches(opts.position_tolerance, opts.orientation_tolerance):
        excess = np.maximum(robot.lower - free.q, 0.0) + np.maximum(free.q - robot.upper, 0.0)
        j = int(np.argmax(excess))
        return base + (
            f"; a configuration outside the limits reaches it (joint {robot.names[j]!r} "
            f"at {free.q[j]:.4g}, limits [{robot.lower[j]:.4g}, {robot.upper[j]:.4g}])"
        )
    return base
