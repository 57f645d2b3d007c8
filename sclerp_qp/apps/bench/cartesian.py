"""``sclerp-qp bench cartesian``: whole Cartesian paths, ``plan_path`` against a stock mink loop.

Two sets of problems, every figure recomputed by MuJoCo on the waypoints' configurations and
judged by CppFlow's criteria (:func:`~sclerp_qp.planning.cartesian.validity.path_validity`:
waypoint errors below 0.1 mm and 0.1°, mjac below 7° (revolute) and 2 cm (prismatic), limits,
no self or environment collision of the model's geoms):

- **TORM**, the three Panda problems of CppFlow's paper (``1cube``, ``2cubes``,
  ``flappy_bird``: 200 waypoints, boxes; :mod:`~sclerp_qp.apps.torm`, the Menagerie Panda with
  jrl's capsules), at clearance 0 (CppFlow's "no collision") and at the default clearance
  (0.01 m). ``plan_path`` chooses its start; the stock loop starts from Menagerie's ``home``
  keyframe and settles onto the first waypoint.
- **Own paths** on every bundled arm: a line, a circle, a square with corners, a helix, a
  figure-eight and a zig-zag (:mod:`.cartesian_paths`), each at placements drawn from a fixed
  seed, no obstacles. The stock loop starts at the placement's configuration (on the first
  waypoint); where it tracks the path within the tolerances and mjac, inside the limits and
  without self-collision, it is the *witness* that the path is feasible. Witnessed paths are all
  kept, and the first unwitnessed placements of each shape as well (up to one a shape and arm).

The stock loop is what a mink user writes: one ``solve_ik`` a waypoint (FrameTask,
ConfigurationLimit, the per-row VelocityLimit), up to three more while the waypoint is not
reached (:func:`~sclerp_qp.apps.bench.stock_mink.stock_mink_waypoints`); it knows no obstacles.
Times are wall-clock in this run, ``plan_path`` and the loop one after the other on each problem
(on a TORM problem three times each, the fastest run counted: a shared machine's load comes and
goes); *ratio* is ``plan_path``'s over the loop's. *False successes* are results with
``success`` True that fail a criterion (must be 0).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ...errors import InvalidInputError
from ...planning.cartesian.planner import plan_path
from ...planning.cartesian.validity import PathValidity, path_validity
from ...planning.options import PlanOptions
from ...robot import bundled as robots
from ..torm import TORM_PROBLEMS, torm_problem, torm_robot
from ._progress import CaseBar
from ._report import bench_command, report_heading, run_record, write_report
from ._table import markdown_table
from .cartesian_paths import SHAPES, placement
from .stock_mink import stock_mink_waypoints

ARMS = ("baxter", "panda", "scara", "ur5e")
SEED = 2121
PANDA_HOME = (0.0, 0.0, 0.0, -1.57079, 0.0, 1.57079, -0.7853)
"""Menagerie's ``home`` keyframe of the Panda: where the stock loop starts a TORM problem."""

CLEARANCES = (0.0, PlanOptions().clearance)
REPEATS = 3
"""Runs of each planner on a TORM problem, one after the other; the fastest is its time."""
PLACEMENTS, QUICK_PLACEMENTS = 3, 1
"""Placements drawn per shape and arm (``--cases``), and with ``--quick``."""

CRITERIA = ("position", "orientation", "mjac_revolute", "limits", "self_collision",
            "environment_collision")  # fmt: skip
SHORT = {"position": "pos", "orientation": "ori", "mjac_revolute": "mjac", "limits": "lim",
         "self_collision": "self", "environment_collision": "env"}  # fmt: skip

COLUMNS = ("problem", "planner", "valid", "failed criteria", "max pos err (mm)",
           "max ori err (deg)", "mjac (deg)", "env clear (mm)", "self clear (mm)", "time (s)",
           "time / stock", "status")  # fmt: skip


class Row(NamedTuple):
    """One planner on one problem."""

    problem: str
    planner: str
    witnessed: bool | None
    valid: bool
    failed: tuple[str, ...]
    position_mm: float
    orientation_deg: float
    mjac_deg: float
    env_mm: float
    self_mm: float
    seconds: float
    ratio: float | None
    status: str
    success: bool | None


def _row(problem, planner, v: PathValidity, seconds, ratio, status, success, witnessed=None):
    return Row(
        problem,
        planner,
        witnessed,
        v.valid,
        v.failed(),
        v["position"].value * 1e3,
        math.degrees(v["orientation"].value),
        math.degrees(v["mjac_revolute"].value),
        v["environment_collision"].value * 1e3,
        v["self_collision"].value * 1e3,
        seconds,
        ratio,
        status,
        success,
    )


def _both(robot, poses, obstacles, clearance, q_stock, name, repeats=1):
    """``plan_path`` and the stock loop on one problem, each run ``repeats`` times one after the
    other (the same results: both are deterministic), timed by their fastest run: their rows."""
    seconds, stock_seconds = [], []
    for _ in range(repeats):
        result = plan_path(robot, poses, obstacles=obstacles, clearance=clearance)
        stock = stock_mink_waypoints(robot, q_stock, poses)
        seconds.append(result.seconds)
        stock_seconds.append(stock.seconds)
    fastest, stock_fastest = min(seconds), min(stock_seconds)
    v = path_validity(robot, result.waypoint_q, poses, obstacles)
    if stock.failed or len(stock.waypoint_index) < len(poses):
        reached = stock.q[stock.waypoint_index] if len(stock.waypoint_index) else stock.q[:1]
        v_stock = path_validity(robot, reached, poses[: len(reached)], obstacles)
        stock_status = f"QP failed at waypoint {len(stock.waypoint_index)}"
    else:
        v_stock = path_validity(robot, stock.q[stock.waypoint_index], poses, obstacles)
        stock_status = "tracked every waypoint"
    status = str(result.status)
    if result.failure is not None:
        status += f" at waypoint {result.failure.waypoint} ({result.failure.reason})"
    ours = _row(name, "plan_path", v, fastest, fastest / stock_fastest, status, result.success)
    theirs = _row(name, "stock mink", v_stock, stock_fastest, None, stock_status, None)
    return ours, theirs, result


def run(out_dir: str | Path = "out", cases: int = PLACEMENTS, quick: bool = False) -> str:
    """Run the benchmark, write ``bench_cartesian.md`` and ``.json``; return the TORM table."""
    placements = QUICK_PLACEMENTS if quick else cases
    if placements < 1:
        raise InvalidInputError(f"cases must be >= 1, got {cases}")
    shapes = tuple(SHAPES)[:2] if quick else tuple(SHAPES)
    bar = CaseBar("bench cartesian", len(TORM_PROBLEMS) * 2 + len(ARMS) * len(shapes) * placements)
    t0 = time.perf_counter()
    panda = torm_robot()
    torm_rows, messages = [], {}
    for name in TORM_PROBLEMS:
        problem = torm_problem(name)
        for clearance in CLEARANCES:
            label = f"{name} (clearance {clearance * 1e3:g} mm)"
            ours, theirs, result = _both(
                panda,
                problem.poses,
                problem.obstacles,
                clearance,
                np.array(PANDA_HOME),
                label,
                1 if quick else REPEATS,
            )
            torm_rows += [ours, theirs]
            messages[label] = result.message
            bar.step(name)
            bar.log(f"{label}: {ours.status}, {ours.seconds:.2f} s")
    own_rows = []
    for arm in ARMS:
        robot = robots.get(arm)
        for shape in shapes:
            unwitnessed = 0
            for i in range(placements):
                q_c, poses = placement(robot, arm, shape, i, SEED)
                label = f"{arm} {shape} #{i}"
                ours, theirs, result = _both(robot, poses, (), None, q_c, label)
                witnessed = theirs.valid
                bar.step(label)
                if not witnessed:
                    unwitnessed += 1
                    if unwitnessed > 1:
                        continue
                own_rows += [ours._replace(witnessed=witnessed),
                             theirs._replace(witnessed=witnessed)]  # fmt: skip
                messages[label] = result.message
    bar.close()
    seconds = time.perf_counter() - t0
    command = bench_command("cartesian", cases, quick)
    summary = _summary(torm_rows, own_rows)
    torm_table = markdown_table(COLUMNS, [_cells(r) for r in torm_rows], text_columns=2)
    own_table = markdown_table(
        ("path", "witness", *COLUMNS[1:]),
        [_cells(r, witness=True) for r in own_rows],
        text_columns=3,
    )
    heading = report_heading("Whole Cartesian paths: plan_path against a stock mink loop", command,
                             seconds)  # fmt: skip
    markdown = (
        f"{heading}\n\n{_doc()}\n\n## TORM (CppFlow's Panda problems)\n\n{torm_table}\n\n"
        f"## Own paths on the bundled arms\n\n{own_table}\n\n## Summary\n\n{summary}\n\n"
        "## Messages\n\n" + "\n".join(f"- {k}: {v}" for k, v in messages.items()) + "\n"
    )
    record = {
        **run_record(command, placements=placements, seconds=round(seconds, 1)),
        "torm": [_finite(r._asdict()) for r in torm_rows],
        "own": [_finite(r._asdict()) for r in own_rows],
        "messages": messages,
    }
    write_report(out_dir, "bench_cartesian", markdown, json.dumps(record, indent=2) + "\n")
    print(torm_table)
    print()
    print(summary)
    return torm_table


def _cells(r: Row, witness: bool = False) -> list[str]:
    failed = ", ".join(SHORT.get(f, f) for f in r.failed) or "–"
    cells = [r.problem]
    if witness:
        cells.append("yes" if r.witnessed else "no")
    cells += [
        r.planner,
        "yes" if r.valid else "no",
        failed,
        f"{r.position_mm:.4f}",
        f"{r.orientation_deg:.4f}",
        f"{r.mjac_deg:.2f}",
        "–" if not math.isfinite(r.env_mm) else f"{r.env_mm:.1f}",
        "–" if not math.isfinite(r.self_mm) else f"{r.self_mm:.1f}",
        f"{r.seconds:.3f}",
        "–" if r.ratio is None else f"{r.ratio:.1f}",
        r.status,
    ]
    return cells


def _summary(torm: list[Row], own: list[Row]) -> str:
    ours_torm = [r for r in torm if r.planner == "plan_path"]
    at_zero = [r for r in ours_torm if "clearance 0 mm" in r.problem]
    at_default = [r for r in ours_torm if r not in at_zero]
    valid_zero = sum(r.valid for r in at_zero)
    worst_ratio = max((r.ratio for r in at_zero if r.ratio is not None), default=float("nan"))
    ours_own = [r for r in own if r.planner == "plan_path"]
    witnessed = [r for r in ours_own if r.witnessed]
    others = [r for r in ours_own if not r.witnessed]
    false = [r.problem for r in ours_torm + ours_own if r.success and not r.valid]
    stock_valid = sum(r.valid for r in torm if r.planner == "stock mink")
    lines = [
        f"- TORM at clearance 0: {valid_zero} of {len(at_zero)} valid by CppFlow's criteria; "
        f"plan_path took at most {worst_ratio:.1f}x the stock loop's time (target: all valid, "
        "at most 10x).",
        f"- TORM at the default clearance: plan_path succeeded on "
        f"{sum(bool(r.success) for r in at_default)} of {len(at_default)} (every row 10 mm clear "
        "of the boxes and between the links), the others failing with the waypoint and reason "
        f"in their status; {sum(r.valid for r in at_default)} of {len(at_default)} are still "
        "valid by CppFlow's criteria (no collision).",
        f"- The stock loop is valid on {stock_valid} of {len(torm) // 2} TORM runs.",
        f"- Own paths: {sum(r.valid for r in witnessed)} of {len(witnessed)} witnessed paths "
        f"valid; of {len(others)} without a witness, {sum(r.valid for r in others)} valid and "
        f"{sum(not r.valid for r in others)} failed, each naming its waypoint and reason.",
        f"- False successes: {len(false)}" + (f" ({', '.join(false)})" if false else "") + ".",
    ]
    return "\n".join(lines)


def _finite(row: dict) -> dict:
    """A row for JSON: infinite distances (no pairs) as None."""
    return {k: None if isinstance(v, float) and not math.isfinite(v) else v for k, v in row.items()}


def _doc() -> str:
    text = (__doc__ or "").split("\n\n", 1)[1]
    return text.strip()
