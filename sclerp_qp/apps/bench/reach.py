"""``sclerp-qp bench reach``: the goal IK on goals pressed against the joint limits.

Before the planner calls a goal ``unreachable``, its goal IK
(:func:`~sclerp_qp.ik.multistart.find_goal_configurations`) must have failed to find any
configuration inside the limits that reaches it. Goals whose configurations lie on the limits
are the hard case for a multi-start IK: random starts converge to the box's faces elsewhere.

Per bundled arm, ``--cases`` goals (default 250; fixed seeds): ``q_goal`` uniform inside the
limits, then one to four joints (at most n) chosen at random set exactly to their lower or upper
limit; ``T_goal = FK(q_goal)``, so a configuration inside the limits reaches every goal. The goal
IK runs as the planner calls it (seed ``q_start`` uniform inside the limits, the default
``ik_samples`` random starts, the case's own random stream). *found*: it returned configurations
and each, checked here by forward kinematics, reaches ``T_goal`` within 1e-4 m and 1e-3 rad
inside the limits; *missed*: it returned none, which the planner would have reported as
``unreachable`` had the screw been blocked (the issue's target: 0 of 1000). *wrong*: it returned
a configuration that fails the check (a false claim; must be 0).
"""

from __future__ import annotations

import json
import time
import zlib
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ...errors import InvalidInputError
from ...geometry.so3 import rotation_angle
from ...ik.multistart import find_goal_configurations
from ...planning.options import PlanOptions
from ...robot import bundled as robots
from ...robot.robot import Robot
from ._progress import CaseBar
from ._report import bench_command, report_heading, run_record, write_report
from ._table import markdown_table

ARMS = ("baxter", "panda", "scara", "ur5e")
SEED = 2026
MOST_PRESSED = 4
"""The most joints of a goal configuration set onto a limit."""

POSITION_TOLERANCE, ORIENTATION_TOLERANCE = 1e-4, 1e-3
QUICK_CASES = 10

COLUMNS = ("arm", "goals", "found", "missed", "wrong", "pressed joints (mean)",
           "starts median / max", "ms / goal")  # fmt: skip


@dataclass(frozen=True)
class ArmReach:
    """One arm's row of the table.

    Attributes:
        arm: The bundled arm.
        goals: Goals tried.
        found: Goals whose returned configurations all pass the FK check.
        missed: Goals for which no configuration was returned.
        wrong: Goals with a returned configuration that fails the check.
        pressed_mean: Mean number of joints on a limit per goal configuration.
        starts_median: Median IK starts the search took per goal.
        starts_max: The most it took.
        ms_median: Median milliseconds per goal.
    """

    arm: str
    goals: int
    found: int
    missed: int
    wrong: int
    pressed_mean: float
    starts_median: float
    starts_max: int
    ms_median: float


def pressed_goal(robot: Robot, arm: str, index: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Case ``index`` of ``arm``: ``(q_start, q_goal, joints pressed)``, from its own stream."""
    rng = np.random.default_rng((SEED, zlib.crc32(arm.encode()), index))
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    q_goal = rng.uniform(lo, hi)
    k = int(rng.integers(1, min(MOST_PRESSED, robot.n) + 1))
    joints = rng.choice(robot.n, size=k, replace=False)
    q_goal[joints] = np.where(rng.random(k) < 0.5, lo[joints], hi[joints])
    return rng.uniform(lo, hi), q_goal, k


def _reaches(robot: Robot, q: np.ndarray, T_goal: np.ndarray) -> bool:
    T = robot.fk(q)
    inside = bool(np.all(q >= robot.lower) and np.all(q <= robot.upper))
    ep = float(np.linalg.norm(T[:3, 3] - T_goal[:3, 3]))
    ew = float(rotation_angle(T[:3, :3].T @ T_goal[:3, :3]))
    return inside and ep <= POSITION_TOLERANCE and ew <= ORIENTATION_TOLERANCE


def run(out_dir: str | Path = "out", cases: int = 250, quick: bool = False) -> str:
    """Run the benchmark, write ``bench_reach.md`` and ``.json`` to ``out_dir``; the table."""
    count = QUICK_CASES if quick else cases
    if count < 1:
        raise InvalidInputError(f"cases must be >= 1, got {cases}")
    defaults = PlanOptions()
    bar = CaseBar("bench reach", count * len(ARMS))
    t0 = time.perf_counter()
    rows, misses = [], []
    for arm in ARMS:
        robot = robots.get(arm)
        found = missed = wrong = 0
        pressed, starts, ms = [], [], []
        for i in range(count):
            q_start, q_goal, k = pressed_goal(robot, arm, i)
            T_goal = robot.fk(q_goal)
            t = time.perf_counter()
            search = find_goal_configurations(
                robot,
                T_goal,
                [q_start],
                defaults.ik_samples,
                np.random.default_rng((SEED, i)),
                POSITION_TOLERANCE,
                ORIENTATION_TOLERANCE,
                defaults.solver,
            )
            ms.append((time.perf_counter() - t) * 1e3)
            pressed.append(k)
            starts.append(search.starts)
            if not search.solutions:
                missed += 1
                misses.append({"arm": arm, "case": i, "q_goal": q_goal.tolist()})
            elif all(_reaches(robot, s.q, T_goal) for s in search.solutions):
                found += 1
            else:
                wrong += 1
            bar.step(arm)
        rows.append(
            ArmReach(
                arm,
                count,
                found,
                missed,
                wrong,
                float(np.mean(pressed)),
                float(np.median(starts)),
                int(max(starts)),
                float(np.median(ms)),
            )
        )
        bar.log(f"{arm}: {found}/{count} found, {missed} missed")
    bar.close()
    seconds = time.perf_counter() - t0
    table = markdown_table(COLUMNS, [_cells(r) for r in rows], text_columns=1)
    total = sum(r.goals for r in rows)
    missed_all = sum(r.missed for r in rows)
    command = bench_command("reach", cases, quick)
    summary = (
        f"{missed_all} of {total} goals missed (target 0); "
        f"{sum(r.wrong for r in rows)} wrong configurations returned."
    )
    heading = report_heading("Goal IK on goals pressed against the limits", command, seconds)
    markdown = f"{heading}\n\n{_doc()}\n\n{table}\n\n{summary}\n"
    record = {
        **run_record(command, cases_per_arm=count, seconds=round(seconds, 1)),
        "rows": [asdict(r) for r in rows],
        "misses": misses,
    }
    write_report(out_dir, "bench_reach", markdown, json.dumps(record, indent=2) + "\n")
    print(table)
    print()
    print(summary)
    return table


def _cells(r: ArmReach) -> list[str]:
    """One arm's row of the table."""
    counts = [str(c) for c in (r.goals, r.found, r.missed, r.wrong)]
    starts = f"{r.starts_median:g} / {r.starts_max}"
    return [r.arm, *counts, f"{r.pressed_mean:.2f}", starts, f"{r.ms_median:.1f}"]


def _doc() -> str:
    """The module docstring's description of the cases, as one paragraph."""
    text = (__doc__ or "").split("\n\n", 2)[2]
    return " ".join(text.split())
