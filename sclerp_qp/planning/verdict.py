"""The verdict on a plan: every figure recomputed from its rows, the status and the message.

:func:`verdict` turns what a method produced (an :class:`~.context.Draft`: rows and the method's
own account) into a :class:`~.result.PlanResult`. Nothing is taken on trust: the pose errors and
the deviation from the screw come from forward kinematics (:func:`~.evaluate.evaluate_path`), the
clearance from ``mj_geomDistance``. A ``qp`` path is cut before a row that comes closer to an
obstacle (or two watched links to each other) than the clearance, or than at the start
(:meth:`~sclerp_qp.ik.collision.ObstacleAvoidance.sinking_row`). The status follows from the rows
(``reached``, ``deviation_exceeded`` beyond ``PlanOptions.max_deviation``, ``blocked`` where a
clearance pair binds, ...), and the message says why: the binding pair (:mod:`.binding`), the
joints on their limits, what the limits force and whether the rest is a detour
(:mod:`.deviation_report`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..geometry.screw import ScrewMotion
from ..ik.collision import ObstacleAvoidance, blocked_message, sinking_sentence
from ..ik.multistart import GoalSearch, pose_ik
from ..robot.kinematic import Kinematic
from .binding import binding_pair, pressed_joints
from .context import PLAN_BUDGET, Draft
from .deviation_report import deviation_report, obstacle_forced
from .evaluate import PathMetrics, evaluate_path
from .options import PlanOptions
from .result import PlanResult, Repair, Status


def verdict(
    robot: Kinematic,
    out: Draft,
    T_goal: NDArray,
    method: str,
    opts: PlanOptions,
    seconds: float,
    avoid: ObstacleAvoidance | None = None,
) -> PlanResult:
    q = np.array(out.rows)
    sink = None if avoid is None else avoid.sinking_row(q)
    if sink is not None and method == "qp":  # no returned row sinks (pinv's are only checked)
        q = q[: sink[0]]
    T_start = robot.kinematics(q[0])[0]
    motion = ScrewMotion.between(T_start, T_goal)
    m = evaluate_path(robot, q, T_start, T_goal)
    note = out.note
    report = None
    if out.repair is not Repair.NONE:
        dev = (m.max_deviation_position, m.max_deviation_orientation)
        near = None if avoid is None else obstacle_forced(avoid, motion)
        report = deviation_report(*dev, out.forced, out.branch_exit, near)
        for sentence in report.sentences:
            note = joined(note, sentence) if note else sentence
    if m.reached(opts.position_tolerance, opts.orientation_tolerance):
        status = Status.JOINT_LIMITS_VIOLATED if m.violations else Status.REACHED
        beyond = _beyond_bound(m, opts.max_deviation, method, out.repair)
        if status is Status.REACHED and beyond:
            status, note = Status.DEVIATION_EXCEEDED, joined(beyond, note)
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
        pressed = "" if method != "qp" else pressed_joints(robot, q[-1], motion)
        if pressed:
            note = joined(note, f"where the rows end (row {len(q) - 1}): {pressed}")
    if m.violations:
        v = m.violations[0]
        note = joined(
            f"joint {v.joint!r} leaves its limits from row {v.row} "
            f"(worst {v.value:.4g} at row {v.worst_row}, limit {v.bound:.4g})",
            note,
        )
    if m.max_joint_step > opts.max_step + 1e-12:
        note = joined(
            f"a joint moves {m.max_joint_step:.3g} between two rows (max_step {opts.max_step})",
            note,
        )
    clear = None if avoid is None else avoid.path_clearance(q)
    reached = m.reached(opts.position_tolerance, opts.orientation_tolerance)
    binding = None
    if clear is not None and not reached:
        binding = binding_pair(avoid, robot, q[-1], motion)
    blocked = None
    if clear is not None:
        blocked = blocked_message(clear, opts.clearance, opts.safety_margin, reached, binding)
    if sink is not None:
        cut = f"the path stops before row {sink[0]}: " if method == "qp" else ""
        blocked = joined(cut + sinking_sentence(*sink), blocked or "")
    inside = None if avoid is None else _goal_inside(avoid, T_goal, opts.clearance)
    if inside is not None and (blocked is not None or not reached):
        blocked = joined(inside, blocked or "")  # the goal first, also where a path got there
    if blocked is not None:
        status, note = Status.BLOCKED, joined(blocked, note)
    closest = None if clear is None else (binding or clear.minimum).names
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
        closest_pair=closest,
        screw_leaves_reach=out.forced,
        screw_branch_exit=out.branch_exit,
        detour_ratio=None if report is None else report.detour_ratio,
    )


def _beyond_bound(
    m: PathMetrics, bound: tuple[float, float] | None, method: str, repair: Repair
) -> str | None:
    """Why a reached path is beyond ``PlanOptions.max_deviation``, or None if within it."""
    if bound is None:
        return None
    position, orientation = m.max_deviation_position, m.max_deviation_orientation
    if position <= bound[0] and orientation <= bound[1]:
        return None
    by = f"method {method}, no repair" if repair is Repair.NONE else f"the {repair} repair"
    return (
        f"the path leaves the screw by {position * 1e3:.2f} mm and {orientation:.3f} rad, beyond "
        f"max_deviation = ({bound[0] * 1e3:.2f} mm, {bound[1]:.3f} rad); it is the closest path "
        f"found ({by})"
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


def joined(first: str, rest: str) -> str:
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
