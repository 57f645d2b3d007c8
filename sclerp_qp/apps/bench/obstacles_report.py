"""``sclerp-qp bench obstacles``' figures: one outcome a column and case, and one table line a
column, arm and set (see :mod:`.obstacles`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...ik.collision import CLEARANCE_TOLERANCE
from . import _table

CLEARANCE = 0.01
"""The clearance asked of the avoiding planner (m)."""


@dataclass(frozen=True)
class Outcome:
    """One column on one case.

    Attributes:
        success: Reached, inside the limits, no jump and clear of the ball (see the module).
        status: The planner's status.
        min_clearance: The smallest robot-ball distance over the rows (m), negative inside.
        deviation_position: Largest distance of a row from the screw path (m).
        deviation_orientation: Largest angle of a row from the screw path (rad).
        seconds: Wall-clock time of the plan.
        rows: Rows of the path.
        detour: A success beyond the detour bound (see the module).
        reported: A success the planner's message calls a detour (``detour_ratio > 2``).
        detour_ratio: The planner's ``res.detour_ratio`` (None without a repair).
    """

    success: bool
    status: str
    min_clearance: float
    deviation_position: float
    deviation_orientation: float
    seconds: float
    rows: int
    detour: bool
    reported: bool
    detour_ratio: float | None


@dataclass(frozen=True)
class Summary:
    """One table line: a column over the cases of one arm and set.

    Attributes:
        arm: The arm.
        set: The ball set.
        column: One of :data:`COLUMNS`.
        cases: Cases run.
        success: Cases that succeed.
        colliding: Cases with a row closer than the clearance to the ball.
        blocked: Cases whose status is ``blocked``.
        detours: Successes beyond the detour bound (see the module).
        reported: Successes the planner's message calls a detour.
        clearance_mm_min: The smallest clearance over all cases (mm).
        clearance_mm_median: Median of the cases' smallest clearance (mm).
        deviation_mm_median: Median of the cases' position deviation (mm).
        deviation_mm_p90: Its 90th percentile (mm).
        ms_median: Median time per case (ms).
    """

    arm: str
    set: str
    column: str
    cases: int
    success: int
    colliding: int
    blocked: int
    detours: int
    reported: int
    clearance_mm_min: float
    clearance_mm_median: float
    deviation_mm_median: float
    deviation_mm_p90: float
    ms_median: float


def summarize(arm: str, ball_set: str, column: str, outcomes: Sequence[Outcome]) -> Summary:
    """The table line of one column."""
    clearance = np.array([o.min_clearance for o in outcomes]) * 1e3
    deviation = np.array([o.deviation_position for o in outcomes]) * 1e3
    return Summary(
        arm=arm,
        set=ball_set,
        column=column,
        cases=len(outcomes),
        success=sum(o.success for o in outcomes),
        colliding=int(np.sum(clearance < (CLEARANCE - CLEARANCE_TOLERANCE) * 1e3)),
        blocked=sum(o.status == "blocked" for o in outcomes),
        detours=sum(o.detour for o in outcomes),
        reported=sum(o.reported for o in outcomes),
        clearance_mm_min=float(clearance.min()),
        clearance_mm_median=float(np.median(clearance)),
        deviation_mm_median=float(np.median(deviation)),
        deviation_mm_p90=float(np.percentile(deviation, 90)),
        ms_median=float(np.median([o.seconds for o in outcomes]) * 1e3),
    )


TABLE_COLUMNS = (
    "arm",
    "ball",
    "planner",
    "success",
    "colliding",
    "blocked",
    "detours",
    "reported",
    "min clearance (mm)",
    "median clearance (mm)",
    "dev. median (mm)",
    "dev. p90 (mm)",
    "ms / case",
)


def markdown_table(summaries: Sequence[Summary]) -> str:
    """One line per arm, ball set and planner."""
    return _table.markdown_table(TABLE_COLUMNS, (_cells(s) for s in summaries))


def _cells(s: Summary) -> list[str]:
    return [
        s.arm,
        s.set,
        s.column,
        f"{s.success}/{s.cases}",
        str(s.colliding),
        str(s.blocked),
        str(s.detours),
        str(s.reported),
        f"{s.clearance_mm_min:.1f}",
        f"{s.clearance_mm_median:.1f}",
        f"{s.deviation_mm_median:.3g}",
        f"{s.deviation_mm_p90:.3g}",
        f"{s.ms_median:.0f}",
    ]
