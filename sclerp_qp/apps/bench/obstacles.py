"""``sclerp-qp bench obstacles``: local moves with a ball in the way, and short moves pressed on
the limits beside boxes by the forearm; the detours the avoiding planner takes.

Ball cases are the ``local`` cases of ``sclerp-qp bench plan``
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

A third set, ``forearm`` (:mod:`.forearm_cases`), on the same arms and the Menagerie Panda with
jrl's capsules: the start has one to three joints on their limits, the goal is a few mm along the
screw, ``box_a`` stands at exactly the clearance + margin from the arm on the forearm's way and
``box_b`` on the other side; the joint line from the start to the goal's configuration (the
*near path*) keeps the clearance within a hair of the screw.

Columns: ``pinv`` and ``qp`` planned without the ball (its clearance measured afterwards), and
``qp`` with ``obstacles=[ball]`` (the forearm set: ``qp`` with both boxes only). A *detour* is a
success farther from the screw than ``max(2 x forced, 10 mm)`` in position or ``max(2 x forced,
0.1 rad)`` in orientation: for the forearm set ``forced`` is the near path's deviation (a path
that close exists), elsewhere the per-pose figure the planner reports (``res.detour_ratio > 2``);
*reported* counts the successes whose own message calls them a detour.

Every figure is recomputed from the rows: forward kinematics for the pose errors and the
deviation from the screw, ``mj_geomDistance`` for the clearance. A case succeeds if it reaches
the goal (1e-4 m, 1e-3 rad), stays inside the limits, moves no joint more than 0.1 between rows,
and keeps every robot geom at least ``clearance - 1e-4`` from the obstacles on every row.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from datetime import datetime, timezone
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...errors import InvalidInputError
from ...geometry.screw import sclerp
from ...ik.collision import CLEARANCE_TOLERANCE, ObstacleAvoidance
from ...planning.deviation_report import DETOUR_FLOOR, DETOUR_RATIO
from ...planning.planner import plan
from ...robot import bundled as robots
from ...robot.obstacles import Sphere
from ...robot.robot import Robot
from ..torm import torm_robot
from ._progress import CaseBar
from ._report import write_report
from .cases import Case, make_cases
from .forearm_cases import forearm_cases
from .obstacles_report import CLEARANCE, Outcome, Summary, markdown_table, summarize
from .runners import Run
from .scoring import score

SETS = ("midpoint", "link", "forearm")
"""Where the obstacles sit: a ball on the hand's screw path, a ball on the middle link's
unobstructed path, two boxes by the forearm of a start pressed on its limits."""

COLUMNS = ("pinv, no ball", "qp, no ball", "qp, avoiding")
"""The planners compared, in table order."""

ARMS = ("baxter", "panda", "ur5e")
"""The arms of the ball sets (the redundant two and a 6-DoF one)."""

FOREARM_ARMS = (*ARMS, "panda_capsules")
"""The arms of the forearm set (``panda_capsules``: ``scenes/panda_capsules.xml``)."""

BALL_RADIUS = 0.05
"""The ball's radius (m) where the start and goal configurations allow it."""

FREE_ENDS = 0.03
"""The least distance (m) between the ball and the arm at the start and at the goal."""

MIN_RADIUS = 0.01
"""Cases whose ball would be smaller than this (m) are skipped."""

QUICK_CASES = 3
"""Cases per arm with ``quick=True``."""


class ObstacleCase(NamedTuple):
    """A benchmark case with its obstacles.

    Attributes:
        case: The move.
        set: One of :data:`SETS`.
        obstacles: The ball, or the two boxes.
        reference: The near path's deviation from the screw ``(m, rad)`` where one is known (the
            forearm set), else None.
    """

    case: Case
    set: str
    obstacles: tuple
    reference: tuple[float, float] | None = None


def ball_cases(robot: Robot, arm: str, count: int) -> tuple[list[ObstacleCase], int]:
    """Up to ``count`` cases per set with their balls, and how many were skipped.

    Only cases that ``qp`` without obstacles solves are used (the benchmark is about the ball).
    """
    out: list[ObstacleCase] = []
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
        for ball_set in SETS[:2]:
            ball = _ball(robot, centres[ball_set], case)
            if ball is None:
                skipped += 1
            else:
                out.append(ObstacleCase(case, ball_set, (ball,)))
    return out, skipped


def forearm_set(robot: Robot, arm: str, count: int) -> list[ObstacleCase]:
    """The forearm set's ``count`` cases (:func:`~.forearm_cases.forearm_cases`)."""
    return [
        ObstacleCase(
            Case(arm, "forearm", c.index, c.q_start, c.q_goal, c.T_goal),
            "forearm",
            c.boxes,
            c.reference,
        )
        for c in forearm_cases(robot, arm, count)
    ]


def _geom_centre(probe: ObstacleAvoidance, q: NDArray, geom: str) -> NDArray:
    probe._set(q)
    return probe.data.geom_xpos[probe.model.geom(geom).id].copy()


def _ball(robot: Robot, centre: NDArray, case: Case) -> Sphere | None:
    """The ball at ``centre``: :data:`BALL_RADIUS`, or less to leave the start and goal free."""
    point = ObstacleAvoidance(robot, [Sphere(centre, 1e-6)], self_collision=False)
    ends = point.path_clearance([case.q_start, case.q_goal])
    radius = min(BALL_RADIUS, float(ends.per_row.min()) - FREE_ENDS)
    return Sphere(centre, radius, name="ball") if radius >= MIN_RADIUS else None


def run_case(robot: Robot, obstacle_case: ObstacleCase) -> dict[str, Outcome]:
    """Every column of the case's set on one case."""
    case, obstacles = obstacle_case.case, obstacle_case.obstacles
    judge = ObstacleAvoidance(robot, obstacles, CLEARANCE, self_collision=False)
    columns = COLUMNS[2:] if obstacle_case.set == "forearm" else COLUMNS
    out = {}
    for column in columns:
        method = "pinv" if column.startswith("pinv") else "qp"
        avoiding = obstacles if column.endswith("avoiding") else ()
        t0 = time.perf_counter()
        res = plan(robot, case.q_start, case.T_goal, method, obstacles=avoiding)
        seconds = time.perf_counter() - t0
        fk = score(robot, case, Run(res.q, res.success, str(res.status), seconds))
        clearance = float(judge.path_clearance(res.q).per_row.min())
        success = fk.success and clearance >= CLEARANCE - CLEARANCE_TOLERANCE
        deviation = (fk.deviation_position, fk.deviation_orientation)
        reported = res.detour_ratio is not None and res.detour_ratio > DETOUR_RATIO
        out[column] = Outcome(
            success=success,
            status=str(res.status),
            min_clearance=clearance,
            deviation_position=deviation[0],
            deviation_orientation=deviation[1],
            seconds=seconds,
            rows=res.rows,
            detour=success and _detour(deviation, obstacle_case.reference, reported),
            reported=success and reported,
            detour_ratio=res.detour_ratio,
        )
    return out


def _detour(deviation: tuple[float, float], reference, reported: bool) -> bool:
    """Beyond ``max(2 x reference, 10 mm / 0.1 rad)`` where a near path is known, else the
    planner's own report."""
    if reference is None:
        return reported
    floor = (DETOUR_RATIO * DETOUR_FLOOR[0], DETOUR_RATIO * DETOUR_FLOOR[1])
    return any(
        d > max(DETOUR_RATIO * r, f) for d, r, f in zip(deviation, reference, floor, strict=True)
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
    for arm in FOREARM_ARMS:
        robot = torm_robot() if arm == "panda_capsules" else robots.get(arm)
        chosen: list[ObstacleCase] = []
        if arm in ARMS:
            chosen, skipped[arm] = ball_cases(robot, arm, count)
        chosen += forearm_set(robot, arm, count)
        bar = CaseBar(f"bench obstacles {arm}", len(chosen))
        outcomes: dict[tuple[str, str], list[Outcome]] = {}
        for i, obstacle_case in enumerate(chosen, start=1):
            result = run_case(robot, obstacle_case)
            for column, outcome in result.items():
                outcomes.setdefault((obstacle_case.set, column), []).append(outcome)
            records.append(_record(arm, obstacle_case, result))
            bar.step(arm)
            bar.log(f"{arm}: {i}/{len(chosen)} cases")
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


def _record(arm: str, obstacle_case: ObstacleCase, result: dict[str, Outcome]) -> dict:
    """One case of the JSON record."""
    case = obstacle_case.case
    return {
        "arm": arm,
        "set": obstacle_case.set,
        "case": case.index,
        "q_start": case.q_start.tolist(),
        "q_goal": case.q_goal.tolist(),
        "obstacles": [_describe(o) for o in obstacle_case.obstacles],
        "near_path_deviation": obstacle_case.reference,
        "columns": {c: asdict(o) for c, o in result.items()},
    }


def _describe(obstacle) -> dict:
    if isinstance(obstacle, Sphere):
        return {"sphere": {"center": obstacle.center, "radius": obstacle.radius}}
    return {
        "box": {
            "center": obstacle.center,
            "half_sizes": obstacle.half_sizes,
            "rotation": np.asarray(obstacle.R).tolist(),
        }
    }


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
        f"row at least {CLEARANCE * 1e3:.0f} mm - 0.1 mm from the obstacles by "
        "`mj_geomDistance`. *colliding*: cases with a row closer than that. *dev.*: largest "
        "distance of a row from the screw path.",
        "",
        f"`forearm`: {count} short moves per arm (2 to 8 mm) whose start has one to three joints "
        "on their limits, beside two boxes by the forearm: `box_a` on the forearm's way at "
        "exactly the clearance + safety margin (12 mm) from the arm, `box_b` 15 to 30 mm on the "
        "other side; the joint line to the goal's configuration (the near path) keeps the "
        "clearance within a hair of the screw (`sclerp_qp/apps/bench/forearm_cases.py`; "
        "`panda_capsules` is `scenes/panda_capsules.xml`). *detours*: successes farther from the "
        "screw than max(2 x forced, 10 mm) or max(2 x forced, 0.1 rad), forced being the near "
        "path's deviation in `forearm` and the planner's per-pose report elsewhere; *reported*: "
        "successes whose message calls them a detour (`res.detour_ratio` > 2).",
    ]
