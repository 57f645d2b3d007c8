"""Judging a benchmark path by forward kinematics from its rows, and summing up a column.

No planner's own claim is taken: every figure is recomputed from the rows
(:func:`~sclerp_qp.planning.evaluate.evaluate_path`). A case succeeds if the last row is within
:data:`POSITION_TOLERANCE` and :data:`ORIENTATION_TOLERANCE` of the goal, every row is inside the
limits (to :data:`LIMIT_TOLERANCE`) and no joint moves more than :data:`MAX_STEP` between rows.
The deviation is a case's largest distance of a row from the screw path, over every case of a
column (successful or not).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...planning.evaluate import PathMetrics, combined_screw_deviation, evaluate_path
from ...robot.robot import Robot
from .cases import Case
from .runners import Run

POSITION_TOLERANCE = 1e-4
"""Final position error of a success (m)."""

ORIENTATION_TOLERANCE = 1e-3
"""Final orientation error of a success (rad)."""

MAX_STEP = 0.1
"""Largest joint move between rows of a success (rad or m)."""

LIMIT_TOLERANCE = 1e-9
"""A row counts as outside the limits beyond this excursion (rad or m)."""


@dataclass(frozen=True)
class CaseResult:
    """How one column did on one case, by forward kinematics from its rows.

    Attributes:
        success: Reached within tolerance, inside the limits, no jump.
        claimed: The planner's own ``res.success`` (None for the stock loop, which claims none).
        status: The planner's status, or ``"ran"`` / ``"qp_failed"`` for the stock loop.
        outside_limits: Some row leaves the limits by more than :data:`LIMIT_TOLERANCE`.
        final_position_error: m.
        final_orientation_error: rad.
        max_limit_violation: rad or m.
        max_joint_step: rad or m.
        deviation_position: Largest distance of a row from the screw path (m).
        deviation_orientation: Largest angle of a row from the screw path (rad).
        seconds: Wall-clock time of the call.
        rows: Rows of the path.
        deviation_combined: Largest combined distance of a row from the screw path, position +
            0.1 m/rad orientation at the jointly nearest point (m-eq).
        repair: The planner's repair (``"none"`` for the stock loop and pinv).
        forced: ``(tau_from, tau_to, distance m-eq)`` of ``res.screw_leaves_reach``, or None.
        branch_exit: ``(tau, joint name)`` of ``res.screw_branch_exit``, or None.
    """

    success: bool
    claimed: bool | None
    status: str
    outside_limits: bool
    final_position_error: float
    final_orientation_error: float
    max_limit_violation: float
    max_joint_step: float
    deviation_position: float
    deviation_orientation: float
    seconds: float
    rows: int
    deviation_combined: float = float("nan")
    repair: str = "none"
    forced: tuple[float, float, float] | None = None
    branch_exit: tuple[float, str] | None = None

    @property
    def false_claim(self) -> bool:
        """The planner claims success but the check by forward kinematics fails."""
        return bool(self.claimed) and not self.success


@dataclass(frozen=True)
class ColumnSummary:
    """One line of the table: a column's figures over the cases of one arm and set.

    Attributes:
        arm: The arm.
        set: The case set.
        column: The planner (one of :data:`COLUMNS`).
        cases: Cases run.
        success: Cases that succeed (by FK).
        false_claims: Cases where ``res.success`` is True but the FK check fails.
        outside_limits: Cases with a row outside the limits.
        max_limit_violation: The largest excursion of a row outside the limits (rad or m).
        deviation_mm_median: Median of the cases' position deviation (mm).
        deviation_mm_p90: 90th percentile of the position deviation (mm).
        deviation_rad_median: Median of the cases' orientation deviation (rad).
        deviation_rad_p90: 90th percentile of the orientation deviation (rad).
        combined_mm_median: Median of the cases' combined deviation (mm-eq).
        combined_mm_p90: Its 90th percentile (mm-eq).
        ms_median: Median time per case (ms).
        rows_median: Median rows per case.
        time_ratio: Median over the cases of this column's time / the stock loop's time.
    """

    arm: str
    set: str
    column: str
    cases: int
    success: int
    false_claims: int
    outside_limits: int
    max_limit_violation: float
    deviation_mm_median: float
    deviation_mm_p90: float
    deviation_rad_median: float
    deviation_rad_p90: float
    combined_mm_median: float
    combined_mm_p90: float
    ms_median: float
    rows_median: float
    time_ratio: float

    @property
    def success_rate(self) -> float:
        """The fraction of cases that succeed."""
        return self.success / self.cases


def score(robot: Robot, case: Case, run: Run) -> CaseResult:
    """Judge a path of ``case`` by forward kinematics from its rows."""
    rows = run.rows
    T_start = robot.fk(case.q_start)
    m: PathMetrics = evaluate_path(robot, rows, T_start, case.T_goal)
    success = (
        m.reached(POSITION_TOLERANCE, ORIENTATION_TOLERANCE)
        and m.max_limit_violation <= LIMIT_TOLERANCE
        and m.max_joint_step <= MAX_STEP + LIMIT_TOLERANCE
        and np.array_equal(rows[0], case.q_start)
    )
    return CaseResult(
        success=bool(success),
        claimed=run.claimed,
        status=run.status,
        outside_limits=m.max_limit_violation > LIMIT_TOLERANCE,
        final_position_error=m.final_position_error,
        final_orientation_error=m.final_orientation_error,
        max_limit_violation=m.max_limit_violation,
        max_joint_step=m.max_joint_step,
        deviation_position=m.max_deviation_position,
        deviation_orientation=m.max_deviation_orientation,
        seconds=run.seconds,
        rows=int(rows.shape[0]),
        deviation_combined=combined_screw_deviation(m.poses, T_start, case.T_goal),
        repair=run.repair,
        forced=run.forced,
        branch_exit=run.branch_exit,
    )


def summarize(
    arm: str, case_set: str, column: str, results: Sequence[CaseResult], baseline: Sequence[float]
) -> ColumnSummary:
    """The table line of ``column``; ``baseline`` holds the stock loop's seconds, case by case."""
    dev_p = np.array([r.deviation_position for r in results]) * 1e3
    dev_r = np.array([r.deviation_orientation for r in results])
    dev_c = np.array([r.deviation_combined for r in results]) * 1e3
    seconds = np.array([r.seconds for r in results])
    return ColumnSummary(
        arm=arm,
        set=case_set,
        column=column,
        cases=len(results),
        success=sum(r.success for r in results),
        false_claims=sum(r.false_claim for r in results),
        outside_limits=sum(r.outside_limits for r in results),
        max_limit_violation=max(r.max_limit_violation for r in results),
        deviation_mm_median=float(np.median(dev_p)),
        deviation_mm_p90=float(np.percentile(dev_p, 90)),
        deviation_rad_median=float(np.median(dev_r)),
        deviation_rad_p90=float(np.percentile(dev_r, 90)),
        combined_mm_median=float(np.median(dev_c)),
        combined_mm_p90=float(np.percentile(dev_c, 90)),
        ms_median=float(np.median(seconds) * 1e3),
        rows_median=float(np.median([r.rows for r in results])),
        time_ratio=float(np.median(seconds / np.asarray(baseline[: len(results)]))),
    )


def lost(exc: BaseException) -> CaseResult:
    """The result of a case whose run raised (or whose worker died): a failure naming it."""
    nan = float("nan")
    return CaseResult(
        success=False,
        claimed=None,
        status=f"error: {type(exc).__name__}: {exc}",
        outside_limits=False,
        final_position_error=nan,
        final_orientation_error=nan,
        max_limit_violation=nan,
        max_joint_step=nan,
        deviation_position=nan,
        deviation_orientation=nan,
        seconds=nan,
        rows=0,
    )
