"""``sclerp-qp bench obstacles``: random local moves with a ball in the way, against no ball.

Cases are the ``local`` cases of ``sclerp-qp bench plan``
(:func:`sclerp_qp.apps.bench.cases.make_cases`:
``q_start`` inside the limits, goal ``FK(clip(q_start + U(-0.5, 0.5)))``), kept where ``qp``
without obstacles succeeds. Each gets a ball placed on the unobstructed path, in one of two sets:

- ``midpoint``: centred on the screw path's midpoint ``p(sclerp(T_start, T_goal, 1/2))``, where
  the hand passes: the hand itself has to leave the screw;
- ``link``: centred on the middle link's geom at the middle row of the unobstructed ``qp`` path:
  a redundant arm can go around it with the hand on the screw.

The radius is :data:`BALL_RADIUS`, shrunk where needed so that the ball keeps
:data:`FREE_ENDS` from the arm at the start and at the goal (a case whose ball would be smaller
than :data:`MIN_RADIUS` is skipped and counted). The ball always intersects the unobstructed
path's links (its centre is on them).

Columns: ``pinv`` and ``qp`` planned without the ball (its clearance measured afterwards), and
``qp`` with ``obstacles=[ball]``. Every figure is recomputed from the rows: forward kinematics
for the pose errors and the deviation from the screw, ``mj_geomDistance`` for the clearance. A
case succeeds if it reaches the goal (1e-4 m, 1e-3 rad), stays inside the limits, moves no joint
more than 0.1 between rows, and keeps every robot geom at least ``clearance - 1e-4`` from the
ball on every row.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...errors import InvalidInputError
from ...geometry.screw import sclerp
from ...ik.collision import CLEARANCE_TOLERANCE, ObstacleAvoidance
from ...planning.planner import plan
from ...robot import bundled as robots
from ...robot.obstacles import Sphere
from ...robot.robot import Robot
from . import _table
from ._progress import CaseBar
from ._report import write_report
from .cases import Case, make_cases
from .runners import Run
from .scoring import score

SETS = ("midpoint", "link")
"""Where the ball sits: on the hand's screw path, or on the middle link's unobstructed path."""

COLUMNS = ("pinv, no ball", "qp, no ball", "qp, avoiding")
"""The planners compared, in table order."""

ARMS = ("baxter", "panda", "ur5e")
"""The arms benchmarked (the redundant two and a 6-DoF one)."""

CLEARANCE = 0.01
"""The clearance asked of the avoiding planner (m)."""

BALL_RADIUS = 0.05
"""The ball's radius (m) where the start and goal configurations allow it."""

FREE_ENDS = 0.03
"""The least distance (m) between the ball and the arm at the start and at the goal."""

MIN_RADIUS = 0.01
"""Cases whose ball would be smaller than this (m) are skipped."""

QUICK_CASES = 3
"""Cases per arm with ``quick=True``."""


class BallCase(NamedTuple):
    """A benchmark case with its ball."""

    case: Case
    set: str
    ball: Sphere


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
    """

    success: bool
    status: str
    min_clearance: float
    deviation_position: float
    deviation_orientation: float
    seconds: float
    rows: int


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
    clearance_mm_min: float
    clearance_mm_median: float
    deviation_mm_median: float
    deviation_mm_p90: float
    ms_median: float


def ball_cases(robot: Robot, arm: str, count: int) -> tuple[list[BallCase], int]:
    """Up to ``count`` cases per set with their balls, and how many were skipped.

    Only cases that ``qp`` without obstacles solves are used (the benchmark is about the ball).
    """
    out: list[BallCase] = []
    skipped = 0
    probe = ObstacleAvoidance(robot, [], self_collision=False)
    middle = probe.robot_geoms[len(probe.robot_geoms) // 2]
    for case in make_cases(robot, arm, "local", count):
        free = plan(robot, case.q_start, case.T_goal)
        if not free.success:
            skipped += 1
            continue
        centres = {
            "midpoint": sclerp(free.T_start, case.T_goal, 0.5)[:3, 3],
            "link": _geom_centre(probe, free.q[len(free.q) // 2], middle),
        }
        for ball_set in SETS:
            ball = _ball(robot, centres[ball_set], case)
            if ball is None:
                skipped += 1
            else:
                out.append(BallCase(case, ball_set, ball))
    return out, skipped


def _geom_centre(probe: ObstacleAvoidance, q: NDArray, geom: str) -> NDArray:
    probe._set(q)
    return probe.data.geom_xpos[probe.model.geom(geom).id].copy()


def _ball(robot: Robot, centre: NDArray, case: Case) -> Sphere | None:
    """The ball at ``centre``: :data:`BALL_RADIUS`, or less to leave the start and goal free."""
    point = ObstacleAvoidance(robot, [Sphere(centre, 1e-6)], self_collision=False)
    ends = point.path_clearance([case.q_start, case.q_goal])
    radius = min(BALL_RADIUS, float(ends.per_row.min()) - FREE_ENDS)
    return Sphere(centre, radius, name="ball") if radius >= MIN_RADIUS else None


def run_case(robot: Robot, ball_case: BallCase) -> dict[str, Outcome]:
    """Every column on one case."""
    case, ball = ball_case.case, ball_case.ball
    judge = ObstacleAvoidance(robot, [ball], CLEARANCE, self_collision=False)
    out = {}
    for column in COLUMNS:
        method = "pinv" if column.startswith("pinv") else "qp"
        obstacles = [ball] if column.endswith("avoiding") else []
        t0 = time.perf_counter()
        res = plan(robot, case.q_start, case.T_goal, method, obstacles=obstacles)
        seconds = time.perf_counter() - t0
        fk = score(robot, case, Run(res.q, res.success, str(res.status), seconds))
        clearance = float(judge.path_clearance(res.q).per_row.min())
        out[column] = Outcome(
            success=fk.success and clearance >= CLEARANCE - CLEARANCE_TOLERANCE,
            status=str(res.status),
            min_clearance=clearance,
            deviation_position=fk.deviation_position,
            deviation_orientation=fk.deviation_orientation,
            seconds=seconds,
            rows=res.rows,
        )
    return out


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
        clearance_mm_min=float(clearance.min()),
        clearance_mm_median=float(np.median(clearance)),
        deviation_mm_median=float(np.median(deviation)),
        deviation_mm_p90=float(np.percentile(deviation, 90)),
        ms_median=float(np.median([o.seconds for o in outcomes]) * 1e3),
    )


def run(out_dir: str | Path = "out", cases: int = 40, quick: bool = False) -> str:
    """Run the benchmark, print it, write ``bench_obstacles.md`` and ``bench_obstacles.json``.

    Args:
        out_dir: The folder to write into (created if missing).
        cases: Random local cases drawn per arm (each gives up to one case per set).
        quick: At most :data:`QUICK_CASES` cases per arm, for a smoke test.

    Returns:
        The markdown table.
    """
    count = min(cases, QUICK_CASES) if quick else cases
    if count < 1:
        raise InvalidInputError(f"cases must be >= 1, got {cases}")
    command = f"sclerp-qp bench obstacles --out {out_dir} --cases {cases}" + (" --quick" * quick)
    t0 = time.perf_counter()
    summaries: list[Summary] = []
    records = []
    skipped: dict[str, int] = {}
    for arm in ARMS:
        robot = robots.get(arm)
        chosen, skipped[arm] = ball_cases(robot, arm, count)
        bar = CaseBar(f"bench obstacles {arm}", len(chosen))
        outcomes: dict[tuple[str, str], list[Outcome]] = {}
        for i, ball_case in enumerate(chosen, start=1):
            result = run_case(robot, ball_case)
            for column, outcome in result.items():
                outcomes.setdefault((ball_case.set, column), []).append(outcome)
            records.append(
                {
                    "arm": arm,
                    "set": ball_case.set,
                    "case": ball_case.case.index,
                    "ball": {"center": ball_case.ball.center, "radius": ball_case.ball.radius},
                    "columns": {c: asdict(o) for c, o in result.items()},
                }
            )
            bar.step(arm)
            bar.log(f"{arm}: {i}/{len(chosen)} ball cases")
        bar.close()
        for ball_set in SETS:
            for column in COLUMNS:
                if (ball_set, column) in outcomes:
                    summaries.append(summarize(arm, ball_set, column, outcomes[(ball_set, column)]))
    seconds = time.perf_counter() - t0
    table = markdown_table(summaries)
    text = "\n".join([*_header(command, count, skipped, seconds), "", table, ""])
    record = {
        "command": command,
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "cases_drawn_per_arm": count,
        "skipped": skipped,
        "seconds": round(seconds, 1),
        "criteria": {
            "clearance_m": CLEARANCE,
            "clearance_tolerance_m": CLEARANCE_TOLERANCE,
            "ball_radius_m": BALL_RADIUS,
            "free_ends_m": FREE_ENDS,
        },
        "summary": [asdict(s) for s in summaries],
        "cases": records,
    }
    write_report(out_dir, "bench_obstacles", text, json.dumps(record, indent=1) + "\n")
    print(text)
    return table


TABLE_COLUMNS = (
    "arm",
    "ball",
    "planner",
    "success",
    "colliding",
    "blocked",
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
        f"{s.clearance_mm_min:.1f}",
        f"{s.clearance_mm_median:.1f}",
        f"{s.deviation_mm_median:.3g}",
        f"{s.deviation_mm_p90:.3g}",
        f"{s.ms_median:.0f}",
    ]


def _header(command: str, count: int, skipped: dict[str, int], seconds: float) -> list[str]:
    skips = ", ".join(f"{arm} {n}" for arm, n in skipped.items())
    return [
        "# Obstacle benchmark",
        "",
        f"`{command}` — {datetime.now(timezone.utc):%Y-%m-%d}; {seconds / 60.0:.1f} min.",
        "",
        f"{count} random `local` cases per arm (those of `sclerp-qp bench plan`), each with a ball "
        f"of radius <= {BALL_RADIUS * 1e3:.0f} mm centred on the unobstructed path: `midpoint` on "
        "the hand's screw path at tau = 1/2, `link` on the middle link at the middle row of the "
        "unobstructed qp path. The ball leaves the arm at least "
        f"{FREE_ENDS * 1e3:.0f} mm clear at the start and the goal; skipped (qp without the ball "
        f"fails, or the ball would be under {MIN_RADIUS * 1e3:.0f} mm): {skips}. Success: goal "
        "within 1e-4 m and 1e-3 rad by FK, inside the limits, no joint step over 0.1, and every "
        f"row at least {CLEARANCE * 1e3:.0f} mm - 0.1 mm from the ball by `mj_geomDistance`. "
        "*colliding*: cases with a row closer than that. *dev.*: largest distance of a row from "
        "the screw path.",
    ]
