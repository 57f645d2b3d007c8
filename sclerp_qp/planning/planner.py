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
from ..geometry.se3 import pose_error
from ..ik.collision import ObstacleAvoidance, sinking_sentence
from ..ik.multistart import IkSolution, find_goal_configurations
from ..robot.kinematic import Kinematic, check_kinematic
from ..robot.obstacles import check_obstacles
from .context import PLAN_BUDGET, BudgetExhausted, Draft, PlanContext
from .diagnostics import Diagnosis, diagnose
from .joint_line import joint_line
from .options import PlanOptions, Progress, ProgressCallback, check_progress
from .pinv import plan_pinv
from .repairs import REPAIRS, RepairProblem, select
from .result import PlanResult, Repair
from .tracker import Track, track
from .verdict import joined, verdict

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
        avoid = ObstacleAvoidance(
            robot, check_obstacles(opts.obstacles), opts.clearance, safety=opts.safety_margin
        )
    if method == "pinv":
        outcome = plan_pinv(robot, q0, T_goal, opts)
    else:
        outcome = _plan_qp(PlanContext.of(robot, opts, avoid, progress), q0, T_goal)
        # Every row inside the limits exactly (the QP box and joint lines stay there up to an ulp).
        outcome.rows = list(np.clip(outcome.rows, robot.lower, robot.upper))
    return verdict(robot, outcome, T_goal, method, opts, time.perf_counter() - t0, avoid)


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
    sink = None if ctx.avoid is None else ctx.avoid.sinking_row(first.rows)
    if sink is None and (first.done or _reaches(ctx, first.rows[-1], T_goal)):
        return Draft(first.rows, iterations)  # on the screw within the tolerances
    note = f"the screw path is blocked at tau = {first.tau:.3f}"
    if sink is not None:  # a row's linearised clearance missed: the rows stop before it
        note = f"the screw path is blocked at row {sink[0]}: {sinking_sentence(*sink)}"
        first = replace(first, rows=first.rows[: sink[0]], tau=0.0)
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
    admissible = [s for s in solutions if ctx.admissible(s.q)]
    if not admissible:
        note = joined(note, _inadmissible_note(ctx, solutions, q0))
        return Draft(first.rows, iterations, note=note)
    solutions = admissible

    solutions.sort(key=lambda s: float(np.abs(s.q - q0).max()))
    problem = RepairProblem(ctx, q0, T_start, T_goal, first, solutions)
    chosen = select(problem, [REPAIRS[name] for name in opts.repairs])
    iterations += chosen.iterations
    best = chosen.best
    if best is None:
        note += "; no repair reached the goal"
        if chosen.refused:
            note += " keeping the clearance: refused " + ", ".join(chosen.refused)
        return Draft(first.rows, iterations, note=note, exhausted=first.exhausted)
    best_note = joined(note, best.note) if best.note else ""
    found = Diagnosis(None, None)
    if not chosen.on_screw and ctx.out_of_time:
        best_note = joined(best_note or note, "the deviation was not diagnosed (time budget)")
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
    return Draft(
        best.rows,
        iterations,
        best.repair,
        best_note,
        forced=found.forced,
        branch_exit=found.branch_exit,
    )


def _reaches(ctx: PlanContext, q: NDArray, T_goal: NDArray) -> bool:
    """True if ``T_world_ee(q)`` is within both tolerances of ``T_goal`` (by FK)."""
    e = pose_error(ctx.robot.kinematics(q)[0], T_goal)
    return ctx.tolerance.met(float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:])))


def _inadmissible_note(ctx: PlanContext, solutions: list[IkSolution], q0: NDArray) -> str:
    """Why every goal configuration found is refused: the pair closest at the nearest one (self
    pairs included), against the clearance; or the user's limits."""
    nearest = min(solutions, key=lambda s: float(np.abs(s.q - q0).max())).q
    pair = None if ctx.avoid is None else ctx.avoid.binding(nearest)
    count = f"every goal configuration found ({len(solutions)})"
    if pair is None:
        return f"{count} violates the user's limits at rest (their rows G dq <= h need h >= 0)"
    clearance = ctx.avoid.clearance * 1e3
    return (
        f"{count} puts a clearance pair closer than the clearance {clearance:.1f} mm; at the one "
        f"nearest q_start, {pair.describe()} are {pair.distance * 1e3:.2f} mm apart"
    )
