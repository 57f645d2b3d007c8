"""What a planner returns: the joint path, its poses, and an honest account of how it went."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from .diagnostics import BranchExit, ForcedDeviation


class Status(str, Enum):
    """How a plan ended. Only ``REACHED`` can come with ``success=True``.

    Attributes:
        REACHED: The last row reaches the goal within tolerance (by forward kinematics).
        JOINT_LIMITS_VIOLATED: The goal was reached but some row leaves the joint limits
            (the ``pinv`` method checks limits, it does not enforce them).
        STUCK: The limits (or obstacles) stop progress although a configuration inside the limits
            that reaches the goal may exist.
        UNREACHABLE: No configuration inside the limits was found that reaches the goal; the path
            ends at the closest pose found.
        MAX_ITERATIONS: The iteration budget ran out before the goal was reached.
        BLOCKED: Obstacles block every path the planner tried (see ``PlanResult.message``).
        ERROR: Planning raised an exception (:func:`~sclerp_qp.planning.batch.plan_many` keeps
            a batch going this way); ``message`` names it, ``q`` holds the start row alone (no
            rows when the start itself is unusable) and the figures are NaN.
        DIVERGED: The ``pinv`` iteration diverged (a row would move a joint by more than pi, or
            to a non-finite value); the path ends at the last row before it.
        DEVIATION_EXCEEDED: The goal was reached inside the limits, but some row leaves the
            screw by more than ``PlanOptions.max_deviation``; ``q`` is the closest path found and
            the message gives its deviation beside the bound.
    """

    REACHED = "reached"
    JOINT_LIMITS_VIOLATED = "joint_limits_violated"
    STUCK = "stuck"
    UNREACHABLE = "unreachable"
    MAX_ITERATIONS = "max_iterations"
    BLOCKED = "blocked"
    ERROR = "error"
    DIVERGED = "diverged"
    DEVIATION_EXCEEDED = "deviation_exceeded"

    def __str__(self) -> str:
        return self.value


class Repair(str, Enum):
    """How the ``qp`` planner repaired a path the limits blocked (see :mod:`.repairs`).

    Attributes:
        NONE: No repair: the screw was followed as it is (or ``pinv``).
        NULL_SPACE: The screw tracked again with the redundancy steered toward a goal
            configuration (on the screw within the tolerances).
        DAMPED: Damped least squares: the hand lags where a singularity asks for unbounded speed.
        PATH: The whole-path optimiser: the closest limit-respecting path to the screw it found.
        BLEND: The screw as a soft task beside a posture on the joint line to a goal configuration.
        JOINT_SPACE: A straight joint-space move; the screw is abandoned.
    """

    NONE = "none"
    NULL_SPACE = "null_space"
    DAMPED = "damped"
    PATH = "path"
    BLEND = "blend"
    JOINT_SPACE = "joint_space"

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class LimitViolation:
    """The worst excursion of one joint outside its limits along a path.

    Attributes:
        joint: The joint's name.
        row: The first row at which the joint is outside its limits.
        worst_row: The row of the largest excursion.
        value: The joint value at ``worst_row`` (rad or m).
        bound: The limit it crosses there (rad or m).
    """

    joint: str
    row: int
    worst_row: int
    value: float
    bound: float

    @property
    def amount(self) -> float:
        """How far outside the limit the joint goes (rad or m, positive)."""
        return abs(self.value - self.bound)


@dataclass(frozen=True)
class PlanResult:
    """A planned joint path from ``q_start`` towards ``T_goal`` and how well it did.

    Every figure is recomputed from the rows ``q`` by forward kinematics; none is taken from the
    solver's own bookkeeping.

    Attributes:
        q: (N, n) joint path; ``q[0]`` is exactly ``q_start``.
        poses: (N, 4, 4) end-effector poses ``T_world_ee`` of each row.
        T_start: The end-effector pose at ``q_start``.
        T_goal: The requested goal pose.
        method: ``"qp"`` or ``"pinv"``.
        status: How the plan ended.
        success: True only if ``status`` is ``REACHED``, every row is inside the limits and no
            joint moves more than ``max_step`` between rows.
        final_position_error: |p_last - p_goal| (m).
        final_orientation_error: The angle of R_last^T R_goal (rad).
        max_limit_violation: The largest excursion of any row outside the limits (0.0 if none).
        violations: One entry per joint that leaves its limits.
        max_deviation_position: The largest distance of a row's position from the screw path (m).
        max_deviation_orientation: The largest angle of a row's orientation from the screw path's
            nearest orientation (rad).
        max_joint_step: The largest change of any joint between consecutive rows (rad or m).
        iterations: Solver iterations spent (one per row for ``pinv``; QP solves for ``qp``).
        seconds: Wall-clock time of the plan.
        repair: What the planner did when the screw path could not be followed (a
            :class:`Repair`, equal to its string value: ``"none"``, ``"null_space"``, ...).
        message: A sentence for the user: what happened and, where it failed, why.
        min_clearance: The smallest distance between a robot geom and an obstacle (m), or None
            when no obstacles were given.
        closest_pair: The names of the two geoms that came closest, or None.
        screw_leaves_reach: Where a repaired path leaves the screw: the stretch of the screw no
            configuration inside the limits was found to reach, and how far (a
            :class:`~sclerp_qp.planning.diagnostics.ForcedDeviation`); None when the path stays on
            the screw, or when every sampled pose of the screw was reached (the deviation is
            then the planner's, not forced by the limits).
        screw_branch_exit: Where a repaired path leaves the screw of an arm without redundancy
            for the motion: the tau at which the only path that follows the screw from
            ``q_start`` takes a joint past its limit (a
            :class:`~sclerp_qp.planning.diagnostics.BranchExit`), so that every path inside the
            limits must leave the screw, even where each pose is reachable on its own; None
            when not shown (a redundant arm, a singularity on the way) or not needed.
        detour_ratio: For a repaired path, its deviation over what the limits are shown to force
            at a pose (``screw_leaves_reach``; zero where every sampled pose was reached), each
            at least 5 mm and 0.05 rad: the larger of the position and orientation ratios. Above
            2 the path is a detour the message names: more than twice the forced deviation and
            more than 10 mm or 0.1 rad off the screw (:mod:`~sclerp_qp.planning.deviation_report`).
            None without a repair, or where ``screw_branch_exit`` forces an amount not shown.
    """

    q: NDArray[np.float64]
    poses: NDArray[np.float64]
    T_start: NDArray[np.float64]
    T_goal: NDArray[np.float64]
    method: str
    status: Status
    success: bool
    final_position_error: float
    final_orientation_error: float
    max_limit_violation: float
    violations: tuple[LimitViolation, ...]
    max_deviation_position: float
    max_deviation_orientation: float
    max_joint_step: float
    iterations: int
    seconds: float
    repair: Repair = Repair.NONE
    message: str = ""
    min_clearance: float | None = None
    closest_pair: tuple[str, str] | None = None
    screw_leaves_reach: ForcedDeviation | None = None
    screw_branch_exit: BranchExit | None = None
    detour_ratio: float | None = None

    @property
    def q_final(self) -> NDArray[np.float64]:
        """The last row of the path."""
        return self.q[-1]

    @property
    def rows(self) -> int:
        """The number of rows N."""
        return int(self.q.shape[0])
