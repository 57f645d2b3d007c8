"""What every stage of one ``qp`` plan shares: the robot, the options, the row bounds and the QP."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInputError
from ..ik.collision import ObstacleAvoidance
from ..ik.collision_limit import CollisionLimit
from ..ik.multistart import GoalSearch
from ..ik.pose_loop import RowBox, RowSolver, Tolerance
from ..ik.row_qp import RowQP
from ..ik.weights import QpWeights
from ..robot.kinematic import Kinematic
from .diagnostics import BranchExit, ForcedDeviation
from .options import PlanOptions, ProgressCallback
from .result import Repair

PLAN_BUDGET = 4
"""A ``qp`` plan spends at most ``PLAN_BUDGET * max_iterations`` QP solves over all its attempts."""

MIN_JOINT_STEP = 1e-6
"""The smallest per-row step (rad or m) a joint may get from ``max_step`` and the speed limits."""


class BudgetExhausted(Exception):
    """Raised inside a plan when its QP solves are spent; the plan ends as ``max_iterations``."""


class BudgetedRow:
    """A :class:`RowSolver` that counts QP solves and raises :class:`BudgetExhausted` past a limit.

    Every QP of a ``qp`` plan goes through its row solver, so this one counter ends every loop of
    the tracker and the repairs, whatever their own bounds.

    Args:
        row: The row solver to count.
        solves: The most solves allowed.
    """

    def __init__(self, row: RowSolver, solves: int) -> None:
        self.row = row
        self.left = int(solves)

    @property
    def exhausted(self) -> bool:
        """True once every solve is spent."""
        return self.left <= 0

    def solve(
        self,
        q: NDArray,
        T_target: NDArray,
        lo: NDArray,
        hi: NDArray,
        posture: NDArray | None = None,
        weights: QpWeights | None = None,
        origin: NDArray | None = None,
    ) -> NDArray | None:
        """The wrapped solve, or :class:`BudgetExhausted` when the budget is spent."""
        if self.left <= 0:
            raise BudgetExhausted
        self.left -= 1
        return self.row.solve(q, T_target, lo, hi, posture, weights, origin)

    def inequalities(self, q: NDArray, margin_scale: float = 1.0) -> tuple[NDArray, NDArray] | None:
        """The wrapped solver's extra rows."""
        return self.row.inequalities(q, margin_scale)


class Bounds(NamedTuple):
    """The joint limits (a hair inside) and the per-row step bound of a plan."""

    lower: NDArray
    upper: NDArray
    step: NDArray

    @classmethod
    def of(cls, robot: Kinematic, max_step: float) -> Bounds:
        """Joint i moves at most ``max_step * v_i / max(v)`` a row (v the velocity limits).

        Raises:
            InvalidInputError: If a joint's step is below :data:`MIN_JOINT_STEP` (a tiny
                ``max_step`` or velocity limits of very different sizes), naming both.
        """
        v = np.asarray(robot.velocity_limits, dtype=float)
        margin = 1e-9 * (robot.upper - robot.lower)
        step = max_step * (v / v.max())
        j = int(np.argmin(step))
        if not step[j] >= MIN_JOINT_STEP:
            raise InvalidInputError(
                f"max_step = {max_step:g} and velocity_limits give joint {robot.names[j]!r} a "
                f"step of {step[j]:.3g} a row, below {MIN_JOINT_STEP:g}; raise max_step or bring "
                f"the velocity limits closer (ratio {v.max() / v[j]:.3g})"
            )
        return cls(robot.lower + margin, robot.upper - margin, step)

    def box(self, q: NDArray) -> RowBox:
        """The box of the row after ``q``: the limits intersected with the step around ``q``."""
        return RowBox.around(q, self.lower, self.upper, self.step)


@dataclass(frozen=True)
class PlanContext:
    """One ``qp`` plan's shared state; the options stay what the user passed.

    Attributes:
        robot: The robot.
        opts: The validated options.
        bounds: The joint limits and per-row step bound.
        row: The row QP (default tasks, the user's mink tasks and limits, obstacle rows).
        guarded: True when rows carry extra constraints (obstacles, user limits), so that a
            joint-space move, which ignores them, is not an option.
        progress: The caller's progress callback (``plan(..., progress=...)``), or None.
        deadline: When ``PlanOptions.time_budget`` ends (``time.perf_counter()`` seconds), or
            inf.
        avoid: The clearance rows' pairs and distances (obstacles and self pairs), or None.
    """

    robot: Kinematic
    opts: PlanOptions
    bounds: Bounds
    row: RowSolver
    guarded: bool
    progress: ProgressCallback | None = None
    deadline: float = math.inf
    avoid: ObstacleAvoidance | None = None

    @classmethod
    def of(
        cls,
        robot: Kinematic,
        opts: PlanOptions,
        avoid: ObstacleAvoidance | None = None,
        progress: ProgressCallback | None = None,
    ) -> PlanContext:
        """The context of a plan: the row QP with the user's tasks and limits (and ``avoid``'s
        clearance rows as a :class:`~sclerp_qp.ik.collision_limit.CollisionLimit`), counted
        against the plan's budget of ``PLAN_BUDGET * max_iterations`` QP solves."""
        limits = [*opts.limits, *([CollisionLimit(robot, avoid)] if avoid else [])]
        row = RowQP(robot, opts.weights, opts.solver, opts.tasks, limits)
        budgeted = BudgetedRow(row, PLAN_BUDGET * opts.max_iterations)
        budget = opts.time_budget
        deadline = math.inf if budget is None else time.perf_counter() + budget
        bounds = Bounds.of(robot, opts.max_step)
        return cls(
            robot,
            opts,
            bounds,
            budgeted,
            bool(limits),
            progress=progress,
            deadline=deadline,
            avoid=avoid,
        )

    @property
    def out_of_time(self) -> bool:
        """True once the plan's time budget has ended."""
        return time.perf_counter() >= self.deadline

    @property
    def tolerance(self) -> Tolerance:
        """The plan's position and orientation tolerances (its ``final`` one ends a path)."""
        return Tolerance(self.opts.position_tolerance, self.opts.orientation_tolerance)

    def admissible(self, q: NDArray) -> bool:
        """True if ``q`` satisfies the extra rows with ``dq = 0`` (e.g. keeps its clearance: a
        configuration at rest needs no safety margin)."""
        rows = self.row.inequalities(q, 0.0)
        return rows is None or bool(np.all(rows[1] >= 0.0))


@dataclass
class Draft:
    """What a method (``qp`` or ``pinv``) hands to the result: its rows and its own account of
    them, a draft that :func:`~.verdict.verdict` checks by forward kinematics before anything is
    reported."""

    rows: list[NDArray]
    iterations: int
    repair: Repair = Repair.NONE
    note: str = ""
    search: GoalSearch | None = None
    forced: ForcedDeviation | None = None
    branch_exit: BranchExit | None = None
    exhausted: bool = False
    diverged: bool = False
