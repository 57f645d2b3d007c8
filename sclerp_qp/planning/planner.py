"""Plan a joint path along the screw motion to a goal pose: the seed's ``pinv`` and the ``qp``.

``pinv`` is the seed paper's iteration: the next pose on the screw from the *current* pose,
``A(t+1) = A(t) (x) (A*(t) (x) A_f)^tau``, and ``q(t+1) = q(t) + beta B(q) (gamma(t+1) - gamma(t))``
with ``B = J_s^+ J_2``. Joint limits are checked along the path and flagged, not enforced.

``qp`` follows the fixed screw ``T(tau) = sclerp(T_start, T_goal, tau)`` with one differential-IK
QP (joint limits and per-row step bounds as hard constraints) per iteration. The tau increment
adapts: it shrinks when a target cannot be reached within the row's bounds and grows when targets
come easily, so that rows stay on the screw. When the limits block the screw, the planner repairs:

1. ``null_space``: find goal configurations inside the limits (multi-start IK) and track the screw
   again from ``q_start`` with a posture term that steers the redundancy toward one of them;
2. ``damped``: follow the screw with damped least squares and let the hand lag where it cannot
   keep up (near a singularity the exact screw asks for unbounded joint speed);
3. ``blend``: follow the screw as a soft task beside a posture task on the joint-space line to a
   goal configuration, with weights from light to stiff until one reaches the goal;
4. ``joint_space``: move in a straight joint-space line to the nearest goal configuration (always
   inside the limits, as the box is convex); the screw path is abandoned and the deviation shows it.
   With extra constraints (obstacles) this last resort is not taken, and goal configurations that
   violate them are not steered toward.

When no configuration inside the limits reaches the goal, the status is ``unreachable``: the path
follows the screw as far as it can, then moves in joint space to the closest configuration the
multi-start IK found (not with obstacles), and the message says whether only the limits forbid it.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import as_transform
from ..errors import InvalidConfigurationError, InvalidInputError, UnknownChoiceError
from ..geometry.dualquat import (
    dq_conj,
    dq_from_transform,
    dq_mul,
    dq_pow,
    dq_to_pose,
    dq_to_transform,
)
from ..geometry.screw import ScrewMotion, get_schedule, screw_distance
from ..geometry.se3 import point_jacobian, pose_error
from ..ik.collision import ObstacleAvoidance, blocked_message, stack_rows
from ..ik.multistart import IkSolution, goal_configurations, solve_ik
from ..ik.qp import InequalityRows, QpWeights, check_solver, qp_step
from ..robot.kinematic import Kinematic
from ..robot.obstacles import check_obstacles
from .evaluate import evaluate_path
from .pinv import pinv_step
from .result import PlanResult, Status

METHODS = ("qp", "pinv")


@dataclass(frozen=True)
class PlanOptions:
    """Options of :func:`plan`, with defaults a user can trust.

    Attributes:
        position_tolerance: The goal is reached within this position error (m).
        orientation_tolerance: And within this orientation error (rad).
        max_step: The most any joint may move between two rows (rad or m). The robot's velocity
            limits scale it per joint: joint i moves at most ``max_step * v_i / max(v)``.
        solver: The qpsolvers backend of the ``qp`` method (``"daqp"``, ``"osqp"``, ...).
        max_iterations: The iteration budget (``pinv``: rows; ``qp``: QP solves per attempt).
        schedule: The tau schedule of ``pinv``: ``"seed"`` or ``"kinlib"``.
        beta: The step gain of ``pinv`` (the seed: 1).
        repair: Whether ``qp`` may repair a path the limits block.
        ik_samples: Random starts of the multi-start IK the repair uses.
        seed: Seed of the random starts, for reproducible plans.
        weights: The QP weights.
        constraints: Extra linear rows ``G dq <= h`` at each configuration (obstacle avoidance
            builds them), or None.
        obstacles: :class:`~sclerp_qp.robot.obstacles.Sphere`, ``Box``, ``Capsule`` primitives (base
            frame, metres) and names of static geoms of the robot's model (``"scene"`` for all of
            them); ``qp`` keeps every robot geom ``clearance`` from each (and non-adjacent links
            from each other), and the result reports the clearance of every method's path.
        clearance: The distance (m) to keep from the obstacles, >= 0.
    """

    position_tolerance: float = 1e-4
    orientation_tolerance: float = 1e-3
    max_step: float = 0.1
    solver: str = "daqp"
    max_iterations: int = 10_000
    schedule: str = "seed"
    beta: float = 1.0
    repair: bool = True
    ik_samples: int = 12
    seed: int = 0
    weights: QpWeights = field(default_factory=QpWeights)
    constraints: InequalityRows | None = None
    obstacles: tuple = ()
    clearance: float = 0.01

    def validated(self) -> PlanOptions:
        """Return self after checking every field; raise naming the first bad one."""
        for name in ("position_tolerance", "orientation_tolerance", "max_step", "beta"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise InvalidInputError(f"{name} must be a positive number, got {value!r}")
        if self.max_iterations < 1:
            raise InvalidInputError(f"max_iterations must be >= 1, got {self.max_iterations}")
        check_solver(self.solver)
        get_schedule(self.schedule)
        if not (np.isfinite(self.clearance) and self.clearance >= 0.0):
            raise InvalidInputError(f"clearance must be >= 0 (m), got {self.clearance!r}")
        check_obstacles(self.obstacles)
        return self


def plan(
    robot: Kinematic,
    q_start: ArrayLike,
    T_goal: ArrayLike,
    method: str = "qp",
    **options: object,
) -> PlanResult:
    """Plan a joint path from ``q_start`` that moves the end effector along the screw to ``T_goal``.

    Args:
        robot: The robot (:class:`sclerp_qp.Robot`).
        q_start: The start configuration (n,), inside the joint limits.
        T_goal: The goal pose ``T_world_ee`` (4x4 rigid transform, metres).
        method: ``"qp"`` (default) or ``"pinv"``.
        **options: Fields of :class:`PlanOptions`.

    Returns:
        The path and its account; every figure recomputed by forward kinematics.

    Raises:
        UnknownChoiceError: For an unknown method, solver, schedule or option name.
        InvalidConfigurationError: For a ``q_start`` of the wrong length, with NaN, or outside the
            limits (naming the joint and by how much).
        InvalidTransformError: For a ``T_goal`` that is not a rigid 4x4 transform.
    """
    opts = _options(method, options)
    q0 = _check_start(robot, q_start)
    return _plan(robot, q0, as_transform(T_goal, "T_goal"), method, opts)


def plan_sequence(
    robot: Kinematic,
    q_start: ArrayLike,
    goals: Sequence[ArrayLike],
    method: str = "qp",
    **options: object,
) -> list[PlanResult]:
    """Plan one segment per goal, each starting from the last row of the one before.

    A segment that fails does not stop the sequence: the next starts where it ended. (A ``pinv``
    segment may end outside the limits; the next one then starts there, as the seed's script does.)

    Returns:
        One :class:`PlanResult` per goal, in order.
    """
    opts = _options(method, options)
    q = _check_start(robot, q_start)
    if len(goals) == 0:
        raise InvalidInputError("goals must contain at least one pose")
    targets = [as_transform(T, f"goals[{i}]") for i, T in enumerate(goals)]
    results: list[PlanResult] = []
    for T_goal in targets:
        results.append(_plan(robot, q, T_goal, method, opts))
        q = results[-1].q_final
    return results


@dataclass
class _Outcome:
    """What a method hands to the result: its rows and its own account of them."""

    rows: list[NDArray]
    iterations: int
    repair: str = "none"
    note: str = ""
    closest: IkSolution | None = None
    exhausted: bool = False


def _plan(
    robot: Kinematic, q0: NDArray, T_goal: NDArray, method: str, opts: PlanOptions
) -> PlanResult:
    t0 = time.perf_counter()
    avoid = None
    if opts.obstacles:
        avoid = ObstacleAvoidance(robot, check_obstacles(opts.obstacles), opts.clearance)
        opts = replace(opts, constraints=stack_rows(opts.constraints, avoid))
    run = _plan_pinv if method == "pinv" else _plan_qp
    outcome = run(robot, q0, T_goal, opts)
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


# --- pinv: the seed ---------------------------------------------------------------------------


def _gamma(A: NDArray) -> NDArray:
    p, Q = dq_to_pose(A)
    return np.concatenate([p, Q])


def _plan_pinv(robot: Kinematic, q0: NDArray, T_goal: NDArray, opts: PlanOptions) -> _Outcome:
    """The seed's steps 0-7; limits are not enforced (the result checks them)."""
    schedule = get_schedule(opts.schedule)
    A_f = dq_from_transform(T_goal)
    q = q0.copy()
    T = robot.kinematics(q)[0]
    initial = screw_distance(T, T_goal)
    tau = schedule.initial_tau
    rows = [q.copy()]
    for _ in range(opts.max_iterations):
        if _close(T, T_goal, opts):
            return _Outcome(rows, len(rows) - 1)
        A = dq_from_transform(T)
        A_next = dq_mul(A, dq_pow(dq_mul(dq_conj(A), A_f), tau))
        gamma, gamma_next = _gamma(A), _gamma(A_next)
        if gamma[3:] @ gamma_next[3:] < 0.0:
            gamma_next[3:] *= -1.0
        q = q + pinv_step(robot.kinematics(q)[1], gamma, gamma_next, opts.beta)
        if not np.all(np.isfinite(q)):
            note = "the pseudo-inverse step diverged (non-finite joint values)"
            return _Outcome(rows, len(rows) - 1, note=note)
        step = screw_distance(T, dq_to_transform(A_next))
        T = robot.kinematics(q)[0]
        rows.append(q.copy())
        tau = schedule.next_tau(tau, screw_distance(T, T_goal), initial, step)
    return _Outcome(rows, len(rows) - 1, exhausted=not _close(T, T_goal, opts))


def _close(T: NDArray, T_goal: NDArray, opts: PlanOptions) -> bool:
    e = pose_error(T, T_goal)
    return bool(
        np.linalg.norm(e[:3]) <= opts.position_tolerance
        and np.linalg.norm(e[3:]) <= opts.orientation_tolerance
    )


# --- qp: track the screw, repair where the limits block it -------------------------------------


@dataclass
class _Track:
    """The outcome of one tracking attempt."""

    rows: list[NDArray]
    tau: float
    iterations: int

    @property
    def done(self) -> bool:
        return self.tau >= 1.0


class _Bounds(NamedTuple):
    """The joint limits (a hair inside) and the per-row step bound of a plan."""

    lower: NDArray
    upper: NDArray
    step: NDArray

    @classmethod
    def of(cls, robot: Kinematic, opts: PlanOptions) -> _Bounds:
        """Joint i moves at most ``max_step * v_i / max(v)`` a row (v the velocity limits)."""
        v = np.asarray(robot.velocity_limits, dtype=float)
        margin = 1e-9 * (robot.upper - robot.lower)
        return cls(robot.lower + margin, robot.upper - margin, opts.max_step * v / v.max())

    def box(self, q: NDArray) -> _RowBox:
        """The box of the row after ``q``: the limits intersected with the step around ``q``."""
        return _RowBox(np.maximum(self.lower, q - self.step), np.minimum(self.upper, q + self.step))


def _track(
    robot: Kinematic,
    q0: NDArray,
    T_start: NDArray,
    T_goal: NDArray,
    opts: PlanOptions,
    q_goal: NDArray | None = None,
) -> _Track:
    """Follow ``sclerp(T_start, T_goal, tau)`` from ``q0``; stop at tau = 1 or where it sticks.

    Each row targets the next tau; up to four QP iterations (the row's displacement bounded by
    the per-joint step) drive the pose error within the tolerances (a third of them at the
    goal). A target that cannot be reached halves the tau increment and is retried from the same
    row; six halvings mean the screw is blocked here. With a goal configuration ``q_goal`` the
    redundancy is steered toward it (a posture term projected into the task's null space), and a
    blocked screw gets up to ``_ESCAPES`` escape rows: hold the current target while pulling the
    posture toward ``q_goal`` with a growing weight, which can get an arm out of a stretched or
    limit-pinned start.
    """
    bounds = _Bounds.of(robot, opts)
    tol_path = (opts.position_tolerance, opts.orientation_tolerance)
    tol_goal = (0.3 * opts.position_tolerance, 0.3 * opts.orientation_tolerance)
    motion = ScrewMotion.between(T_start, T_goal)
    dist = screw_distance(T_start, T_goal)
    dtau_max = 1.0 / max(1.0, dist.translation / 0.01, dist.angle / 0.03)
    dtau, escapes = dtau_max, 0
    q, tau, iterations = q0.copy(), 0.0, 0
    rows = [q.copy()]
    if q_goal is not None:
        rows += _self_motion(robot, q0, T_start, q_goal, bounds, opts)
        q = rows[-1].copy()
    while tau < 1.0 and iterations < opts.max_iterations:
        tau_next = min(1.0, tau + dtau)
        box = bounds.box(q)
        T_target = motion.at(tau_next)
        tol = tol_goal if tau_next >= 1.0 else tol_path
        row = _reach(robot, q, T_target, box, tol, opts, q_goal)
        if not row.ok and q_goal is not None:
            row = _reach(robot, q, T_target, box, tol, opts, None)
        iterations += row.solves
        if row.ok:
            q, tau = row.q, tau_next
            rows.append(q.copy())
            dtau, escapes = min(dtau_max, 1.5 * dtau), 0
        elif escapes and row.error_after < 0.9 * row.error_before:
            q = row.q  # off the screw after an escape: a row that closes part of the gap
            rows.append(q.copy())
        elif dtau > dtau_max / 64.0:
            dtau *= 0.5
        elif q_goal is not None and escapes < _ESCAPES:
            q = _escape(robot, q, motion.at(tau), box, q_goal, opts, 1e-3 * 2.0**escapes)
            rows.append(q.copy())
            iterations += 1
            dtau, escapes = dtau_max, escapes + 1
        else:
            break
    return _Track(rows, tau, iterations)


_ESCAPES = 6


@dataclass(frozen=True)
class _RowBox:
    """The joint box of one row: the limits intersected with the step bound around the row."""

    lo: NDArray
    hi: NDArray


class _Row(NamedTuple):
    """One row's attempt: the configuration, whether it reached the target, and its cost."""

    q: NDArray
    ok: bool
    solves: int
    error_before: float
    error_after: float


def _reach(
    robot: Kinematic,
    q_row: NDArray,
    T_target: NDArray,
    box: _RowBox,
    tol: tuple[float, float],
    opts: PlanOptions,
    q_goal: NDArray | None,
    max_solves: int = 4,
) -> _Row:
    """Drive ``T_world_ee`` to ``T_target`` within the row's box; ok if within ``tol``.

    With ``q_goal`` the posture reference is the null-space part of the way to ``q_goal``, scaled
    to half the row's box so that the box rarely binds (where it binds, the posture would bias
    the task, and the caller retries without it).
    """
    q = q_row
    error_before = error = np.inf
    for k in range(max_solves + 1):
        T, J_s = robot.kinematics(q)
        e = pose_error(T, T_target)
        ep, ew = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
        error, previous = ep + 0.1 * ew, error
        if k == 0:
            error_before = error
        if ep <= tol[0] and ew <= tol[1]:
            return _Row(q, True, k, error_before, error)
        if k == max_solves or error > 0.5 * previous:  # the box binds: more solves won't help
            break
        J = point_jacobian(T, J_s)
        dq_ref = None
        if q_goal is not None:
            r = _null_space(J, opts.weights) @ (q_goal - q)
            half = 0.5 * np.minimum(box.hi - q_row, q_row - box.lo).min()
            dq_ref = r * min(1.0, half / max(np.abs(r).max(), 1e-12))
        G, h = _inequalities(opts, q)
        dq = qp_step(
            J, e, box.lo - q, box.hi - q, opts.weights, dq_ref, solver=opts.solver, G=G, h=h
        )
        if dq is None:
            return _Row(q, False, k + 1, error_before, error)
        q = np.clip(q + dq, box.lo, box.hi)
    return _Row(q, False, max_solves, error_before, error)


def _self_motion(
    robot: Kinematic,
    q0: NDArray,
    T_hold: NDArray,
    q_goal: NDArray,
    bounds: _Bounds,
    opts: PlanOptions,
    max_rows: int = 40,
) -> list[NDArray]:
    """Rows that hold ``T_hold`` while the redundancy moves toward ``q_goal`` (its null space).

    A stretched arm has a self-motion (upper-arm and forearm rolls are coaxial) that decides which
    way the elbow will bend; taking it before the screw starts lets the tracker follow the screw
    on the branch of ``q_goal``. Stops when the null-space part of ``q_goal - q`` stops shrinking.
    """
    rows: list[NDArray] = []
    q, remaining = q0, np.inf
    for _ in range(max_rows):
        T, J_s = robot.kinematics(q)
        J = point_jacobian(T, J_s)
        r = _null_space(J, opts.weights) @ (q_goal - q)
        size = float(np.abs(r).max())
        if size < 1e-3 or size > 0.98 * remaining:
            break
        remaining = size
        box = bounds.box(q)
        G, h = _inequalities(opts, q)
        e = pose_error(T, T_hold)
        dq = qp_step(J, e, box.lo - q, box.hi - q, opts.weights, r, solver=opts.solver, G=G, h=h)
        if dq is None:
            break
        q = np.clip(q + dq, box.lo, box.hi)
        rows.append(q.copy())
    return rows


def _escape(
    robot: Kinematic,
    q: NDArray,
    T_hold: NDArray,
    box: _RowBox,
    q_goal: NDArray,
    opts: PlanOptions,
    posture: float,
) -> NDArray:
    """One row that holds ``T_hold`` as well as it can while pulling the posture to ``q_goal``."""
    T, J_s = robot.kinematics(q)
    e = pose_error(T, T_hold)
    G, h = _inequalities(opts, q)
    dq = qp_step(
        point_jacobian(T, J_s),
        e,
        box.lo - q,
        box.hi - q,
        replace(opts.weights, posture=posture),
        np.clip(q_goal - q, box.lo - q, box.hi - q),
        solver=opts.solver,
        G=G,
        h=h,
    )
    return q if dq is None else np.clip(q + dq, box.lo, box.hi)


def _inequalities(opts: PlanOptions, q: NDArray) -> tuple[NDArray | None, NDArray | None]:
    """The extra rows ``G dq <= h`` at ``q``, or ``(None, None)``."""
    rows = None if opts.constraints is None else opts.constraints(q)
    return (None, None) if rows is None else rows


def _null_space(J: NDArray, weights: QpWeights) -> NDArray:
    """The projector ``I - J_w^+ J_w`` onto the null space of the weighted task Jacobian."""
    Jw = weights.task[:, None] * J
    return np.eye(J.shape[1]) - Jw.T @ np.linalg.solve(Jw @ Jw.T + 1e-10 * np.eye(6), Jw)


def _plan_qp(robot: Kinematic, q0: NDArray, T_goal: NDArray, opts: PlanOptions) -> _Outcome:
    """Track the screw from ``q0``; repair (see the module docstring) where the limits block it."""
    T_start = robot.kinematics(q0)[0]
    first = _track(robot, q0, T_start, T_goal, opts)
    iterations = first.iterations
    if first.done:
        return _Outcome(first.rows, iterations)
    note = f"the screw path is blocked at tau = {first.tau:.3f}"
    if not opts.repair:
        return _Outcome(first.rows, iterations, note=note + " (repair disabled)")

    q_stuck = first.rows[-1]
    solutions, closest = goal_configurations(
        robot,
        T_goal,
        [q_stuck, q0],
        opts.ik_samples,
        np.random.default_rng(opts.seed),
        opts.position_tolerance,
        opts.orientation_tolerance,
        opts.solver,
    )
    step = _Bounds.of(robot, opts).step
    guarded = opts.constraints is not None  # a joint-space move would ignore the obstacles
    if not solutions:
        rows = first.rows if guarded else first.rows + _joint_line(q_stuck, closest.q, step)[1:]
        return _Outcome(rows, iterations, "none" if guarded else "joint_space", note, closest)
    solutions = [s for s in solutions if _admissible(opts, s.q)]
    if not solutions:
        note += "; every goal configuration found violates the extra constraints (obstacles)"
        return _Outcome(first.rows, iterations, note=note)

    solutions.sort(key=lambda s: float(np.abs(s.q - q0).max()))
    attempt = _track(robot, q0, T_start, T_goal, opts, q_goal=solutions[0].q)
    iterations += attempt.iterations
    if attempt.done:
        return _Outcome(attempt.rows, iterations, "null_space")
    damped = _damped(robot, q0, T_start, T_goal, opts)
    iterations += damped.iterations
    if damped.done:
        return _Outcome(damped.rows, iterations, "damped")
    for weight in _BLEND_WEIGHTS:
        for sol in solutions[:2]:
            blend = _blend(robot, q0, T_start, T_goal, sol.q, weight, opts)
            iterations += blend.iterations
            if blend.done:
                return _Outcome(blend.rows, iterations, "blend")

    if guarded:
        return _Outcome(first.rows, iterations, note=note + "; no repair keeps the constraints")
    nearest = min(solutions, key=lambda s: float(np.abs(s.q - q_stuck).max()))
    rows = first.rows + _joint_line(q_stuck, nearest.q, step)[1:]
    return _Outcome(rows, iterations, "joint_space", note + "; finished with a joint-space move")


def _admissible(opts: PlanOptions, q: NDArray) -> bool:
    """True if ``q`` satisfies the extra rows with ``dq = 0`` (e.g. keeps its clearance)."""
    _, h = _inequalities(opts, q)
    return h is None or bool(np.all(h >= 0.0))


_DAMPED_WEIGHTS = QpWeights(damping=1e-4, posture=0.0)
_DAMPED_GIVE_UP = (0.05, 0.5)


def _damped(
    robot: Kinematic, q0: NDArray, T_start: NDArray, T_goal: NDArray, opts: PlanOptions
) -> _Track:
    """Follow the screw with damped least squares, letting the hand lag where it cannot keep up.

    Near a singularity the exact screw asks for unbounded joint speed; here every row targets the
    next pose on a fixed grid, keeps the best it can reach within its bounds, and moves on, so the
    hand falls behind and off the screw only there (the deviation shows how far). It gives up
    when the hand falls ``_DAMPED_GIVE_UP`` (m, rad) behind, which means the limits, not a
    singularity, are in the way. A final phase converges on ``T_goal``.
    """
    bounds = _Bounds.of(robot, opts)
    tol = (opts.position_tolerance, opts.orientation_tolerance)
    damped = replace(opts, weights=replace(opts.weights, damping=_DAMPED_WEIGHTS.damping))
    motion = ScrewMotion.between(T_start, T_goal)
    dist = screw_distance(T_start, T_goal)
    k = int(np.ceil(max(1.0, dist.translation / 0.01, dist.angle / 0.03)))
    q, rows, iterations = q0.copy(), [q0.copy()], 0
    for i in range(1, k + 1):
        box = bounds.box(q)
        row = _reach(robot, q, motion.at(i / k), box, tol, damped, None)
        iterations += row.solves
        q = row.q
        rows.append(q.copy())
        e = pose_error(robot.kinematics(q)[0], motion.at(i / k))
        if np.linalg.norm(e[:3]) > _DAMPED_GIVE_UP[0] or np.linalg.norm(e[3:]) > _DAMPED_GIVE_UP[1]:
            return _Track(rows, 0.0, iterations)
    return _converge(robot, rows, T_goal, bounds, opts, iterations, max_rows=40)


_BLEND_WEIGHTS = (0.001, 0.01, 0.1, 1.0, 10.0)
_SETTLE = 50


def _blend(
    robot: Kinematic,
    q0: NDArray,
    T_start: NDArray,
    T_goal: NDArray,
    q_goal: NDArray,
    weight: float,
    opts: PlanOptions,
) -> _Track:
    """Follow the screw as a soft task beside a posture task on the joint line to ``q_goal``.

    Row k targets ``T(tau_k)`` and the posture ``q0 + tau_k (q_goal - q0)`` with cost ``weight``;
    both references reach their goals together, so the rows cannot stall. Up to ``_SETTLE`` rows
    at ``T_goal`` and ``q_goal`` follow, then a final phase without posture converges on
    ``T_goal``. Larger weights stay closer to the joint line (and farther
    from the screw).
    """
    bounds = _Bounds.of(robot, opts)
    motion = ScrewMotion.between(T_start, T_goal)
    dist = screw_distance(T_start, T_goal)
    joint_rows = np.abs(q_goal - q0) / bounds.step
    k = int(np.ceil(max(1.0, dist.translation / 0.01, dist.angle / 0.03, *joint_rows)))
    weights = replace(opts.weights, posture=weight)
    q, rows, iterations = q0.copy(), [q0.copy()], 0
    for i in range(1, k + _SETTLE + 1):
        tau = min(1.0, i / k)
        box = bounds.box(q)
        T, J_s = robot.kinematics(q)
        e = pose_error(T, motion.at(tau))
        if tau >= 1.0 and np.linalg.norm(e[:3]) < 1e-3 and np.linalg.norm(e[3:]) < 1e-2:
            break
        dq_ref = q0 + tau * (q_goal - q0) - q
        if i <= k:  # on the way a row's pull is at most its box; settling, a spring on the lag
            dq_ref = np.clip(dq_ref, box.lo - q, box.hi - q)
        J = point_jacobian(T, J_s)
        G, h = _inequalities(opts, q)
        dq = qp_step(J, e, box.lo - q, box.hi - q, weights, dq_ref, solver=opts.solver, G=G, h=h)
        iterations += 1
        if dq is not None:
            q = np.clip(q + dq, box.lo, box.hi)
        rows.append(q.copy())
    return _converge(robot, rows, T_goal, bounds, opts, iterations, max_rows=20)


def _converge(
    robot: Kinematic,
    rows: list[NDArray],
    T_goal: NDArray,
    bounds: _Bounds,
    opts: PlanOptions,
    iterations: int,
    max_rows: int,
) -> _Track:
    """Append rows from ``rows[-1]`` that converge on ``T_goal`` (a third of the tolerances)."""
    tol = (0.3 * opts.position_tolerance, 0.3 * opts.orientation_tolerance)
    q = rows[-1]
    for _ in range(max_rows):
        row = _reach(robot, q, T_goal, bounds.box(q), tol, opts, None)
        iterations += row.solves
        if row.solves == 0:
            return _Track(rows, 1.0, iterations)
        q = row.q
        rows.append(q.copy())
        if row.ok:
            return _Track(rows, 1.0, iterations)
    return _Track(rows, 0.0, iterations)


def _joint_line(q_a: NDArray, q_b: NDArray, step: NDArray) -> list[NDArray]:
    """Rows on the straight joint-space line from ``q_a`` to ``q_b``, each within ``step``."""
    k = max(1, int(np.ceil(np.max(np.abs(q_b - q_a) / step))))
    return [q_a + (q_b - q_a) * (i / k) for i in range(k + 1)]


# --- the result -------------------------------------------------------------------------------


def _result(
    robot: Kinematic,
    out: _Outcome,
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
    elif out.closest is not None:
        status = Status.UNREACHABLE
        note = _unreachable_note(robot, T_goal, out.closest, opts)
    elif out.exhausted:
        status = Status.MAX_ITERATIONS
        note = f"the goal was not reached within {opts.max_iterations} iterations"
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
    )


def _joined(first: str, rest: str) -> str:
    """``first; rest``, or ``first`` alone when there is no rest."""
    return f"{first}; {rest}" if rest else first


def _unreachable_note(
    robot: Kinematic, T_goal: NDArray, closest: IkSolution, opts: PlanOptions
) -> str:
    free = solve_ik(robot, T_goal, closest.q, within_limits=False, solver=opts.solver)
    base = (
        f"no configuration inside the limits reaches the goal; the closest found is "
        f"{closest.position_error * 1e3:.1f} mm and {closest.orientation_error:.3f} rad away"
    )
    if free.reaches(opts.position_tolerance, opts.orientation_tolerance):
        excess = np.maximum(robot.lower - free.q, 0.0) + np.maximum(free.q - robot.upper, 0.0)
        j = int(np.argmax(excess))
        return base + (
            f"; the goal is reachable only outside the limits (joint {robot.names[j]!r} "
            f"at {free.q[j]:.4g}, limits [{robot.lower[j]:.4g}, {robot.upper[j]:.4g}])"
        )
    return base
