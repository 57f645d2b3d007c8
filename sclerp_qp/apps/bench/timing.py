"""Benchmark: toppra trajectories of planned paths against the bang-bang bound.

Run with ``sclerp-qp bench timing``. Per bundled arm, random local moves (as ``bench plan``'s
local set: q_start uniform inside the limits with 5% margins, goal = FK of
clip(q_start + U(-0.5, 0.5))) are planned with ``qp`` and timed with
:func:`sclerp_qp.time_parameterize`. Every trajectory is checked as a user would: sampled every
1 ms, velocity and acceleration by finite differences against the limits, distance of the
samples from the rows' polyline. The duration is compared with the rest-to-rest bang-bang time of
the slowest joint over its total travel, a bound no trajectory beats. For contrast, toppra's own
recipe (a cubic ``SplineInterpolator`` through the rows, default grid, no check) is timed and
checked the same way.
"""

from __future__ import annotations

import json
import os
import platform
import time
from importlib.metadata import version
from pathlib import Path
from typing import NamedTuple

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint

from ...errors import InvalidInputError
from ...planning.planner import plan, plan_sequence
from ...robot import bundled as robots
from ...timing import time_parameterize
from ...timing.path import polyline_distance
from ._progress import CaseBar
from ._report import write_report
from ._table import markdown_table

DT = 1e-3
"""Sampling step (s) of the finite-difference check."""


class Case(NamedTuple):
    """One timed path.

    Attributes:
        ratio: Duration / bang-bang bound.
        path_ratio: Duration / the larger of that bound and the along-the-path bound
            (:func:`path_speed_time`).
        seconds: Time to compute the trajectory (s).
        v: Largest |velocity| / limit by 1 ms finite differences.
        a: Largest |acceleration| / limit by 1 ms finite differences.
        deviation: Largest distance of the 1 ms samples from the rows' polyline (rad).
        stops: Stops inside the motion (where the rows turn back).
        spline_a: The same for toppra's spline recipe: acceleration / limit.
        spline_outside: How far its samples leave the joint limits (rad).
        spline_deviation: Its largest distance from the rows' polyline (rad).
    """

    ratio: float
    path_ratio: float
    seconds: float
    v: float
    a: float
    deviation: float
    stops: int
    spline_a: float
    spline_outside: float
    spline_deviation: float


def path_speed_time(rows: np.ndarray, velocity_limits: np.ndarray) -> float:
    """The time to run along the rows' polyline at full speed with unlimited acceleration:
    ``Σ_segments max_j |Δq_j| / v_j``. No motion along the rows is faster (it ignores the
    ≤ 2 mrad corner blends)."""
    return float((np.abs(np.diff(rows, axis=0)) / velocity_limits).max(axis=1).sum())


def _differences(q: np.ndarray, vlim: np.ndarray, alim: np.ndarray) -> tuple[float, float]:
    v = np.diff(q, axis=0) / DT
    a = np.diff(q, 2, axis=0) / DT**2
    return float((np.abs(v) / vlim).max()), float((np.abs(a) / alim).max())


def _spline_recipe(robot, rows: np.ndarray) -> np.ndarray | None:
    """toppra's documented recipe: a cubic spline through the rows, default grid; 1 ms samples
    (None where toppra finds no parameterisation)."""
    vlim, alim = robot.velocity_limits, robot.acceleration_limits
    path = toppra.SplineInterpolator(np.linspace(0.0, 1.0, len(rows)), rows)
    constraints = [
        toppra.constraint.JointVelocityConstraint(np.column_stack([-vlim, vlim])),
        toppra.constraint.JointAccelerationConstraint(np.column_stack([-alim, alim])),
    ]
    algo = toppra.algorithm.TOPPRA(constraints, path, parametrizer="ParametrizeConstAccel")
    traj = algo.compute_trajectory()
    if traj is None:
        return None
    return traj(np.arange(0.0, traj.duration, DT))


def _case(robot, rows: np.ndarray, path) -> Case:
    t0 = time.perf_counter()
    traj = time_parameterize(robot, path)
    seconds = time.perf_counter() - t0
    t, q, _, _ = traj.sample(DT)
    q = q[:-1] if len(t) > 1 and t[-1] - t[-2] < DT * (1 - 1e-9) else q
    v, a = _differences(q, traj.velocity_limits, traj.acceleration_limits)
    spline = _spline_recipe(robot, rows)
    if spline is None:
        spline_a = spline_outside = spline_deviation = float("nan")
    else:
        _, spline_a = _differences(spline, robot.velocity_limits, robot.acceleration_limits)
        outside = np.maximum(robot.lower - spline, 0.0) + np.maximum(spline - robot.upper, 0.0)
        spline_outside = float(outside.max())
        spline_deviation = float(polyline_distance(spline[::5], rows).max())
    along = path_speed_time(rows, traj.velocity_limits)
    return Case(
        ratio=traj.optimality_ratio,
        path_ratio=traj.duration / max(traj.lower_bound, along),
        seconds=seconds,
        v=v,
        a=a,
        deviation=float(polyline_distance(q, rows).max()),
        stops=len(traj.stops),
        spline_a=spline_a,
        spline_outside=spline_outside,
        spline_deviation=spline_deviation,
    )


def _worst(values, scale: float = 1.0, digits: int = 3) -> str:
    """The largest finite value, and how many were nan (the recipe failed)."""
    values = np.array(list(values), dtype=float)
    finite = values[np.isfinite(values)]
    text = f"{scale * finite.max():.{digits}f}" if len(finite) else "–"
    failed = len(values) - len(finite)
    return text + (f" ({failed} failed)" if failed else "")


def _local_goal(robot, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    margin = 0.05 * (robot.upper - robot.lower)
    lo, hi = robot.lower + margin, robot.upper - margin
    q0 = rng.uniform(lo, hi)
    return q0, robot.fk(np.clip(q0 + rng.uniform(-0.5, 0.5, robot.n), lo, hi))


def run(out_dir: str | Path = "out", cases: int = 20, quick: bool = False) -> str:
    """Time random local moves on every bundled arm, print and write ``bench_timing.md``/``.json``.

    Args:
        out_dir: Folder for the result files (created if missing).
        cases: Random local moves per arm (plus one two-goal ``plan_sequence`` per 5 cases).
        quick: Three cases per arm, for a smoke test.

    Returns:
        The markdown table.
    """
    cases = 3 if quick else cases
    if cases < 1:
        raise InvalidInputError(f"cases must be >= 1, got {cases}")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    rows_out, record = [], {}
    bar = CaseBar("bench timing", len(robots.BUNDLED) * cases)
    for name in robots.BUNDLED:
        robot = robots.get(name)
        rng = np.random.default_rng(11)
        results: dict[str, list[Case]] = {"move": [], "sequence": []}
        for i in range(cases):
            q0, goal = _local_goal(robot, rng)
            res = plan(robot, q0, goal, method="qp")
            results["move"].append(_case(robot, res.q, res))
            if i % 5 == 0:
                _, goal2 = _local_goal(robot, rng)
                seq = plan_sequence(robot, q0, [goal, goal2], method="qp")
                rows = np.vstack([seq[0].q, seq[1].q[1:]])
                results["sequence"].append(_case(robot, rows, seq))
            bar.step(name)
        for kind, found in results.items():
            if not found:
                continue
            ratio = np.array([c.ratio for c in found])
            path_ratio = np.array([c.path_ratio for c in found])
            ms = 1e3 * np.array([c.seconds for c in found])
            free = np.array([c.stops == 0 for c in found])
            rows_out.append(
                [
                    name,
                    kind,
                    str(len(found)),
                    f"{np.median(ratio):.2f} / {ratio.max():.2f}",
                    f"{(ratio <= 2.0).sum()} / {len(found)}",
                    f"{ratio[free].max():.2f}" if free.any() else "–",
                    f"{np.median(path_ratio):.2f} / {path_ratio.max():.2f}",
                    str(int((~free).sum())),
                    f"{max(c.v for c in found):.4f} / {max(c.a for c in found):.4f}",
                    f"{1e3 * max(c.deviation for c in found):.2f}",
                    f"{np.median(ms):.0f} / {ms.max():.0f}",
                    _worst(c.spline_a for c in found),
                    _worst((c.spline_outside for c in found), 1e3, 1),
                    _worst((c.spline_deviation for c in found), 1e3, 1),
                ]
            )
            record[f"{name}/{kind}"] = [c._asdict() for c in found]
    bar.close()
    columns = (
        "arm",
        "path",
        "cases",
        "duration / bound, median / max",
        "within 2× bound",
        "max ratio, paths without stops",
        "duration / path bound, median / max",
        "paths with stops",
        "max v / limit, a / limit (1 ms diff.)",
        "max dev. (mrad)",
        "ms to time, median / max",
        "spline recipe: max a / limit",
        "spline: outside limits (mrad)",
        "spline: dev. (mrad)",
    )
    table = markdown_table(columns, rows_out, text_columns=2)
    note = (
        f"toppra {version('toppra')}, numpy {np.__version__}, Python "
        f"{platform.python_version()}, {platform.machine()}, {os.cpu_count()} CPUs, 1-min load "
        f"average {load:.2f} at the start{' (quick run)' if quick else ''}. *bound*: the "
        "rest-to-rest bang-bang time of the slowest joint over its total travel. *path bound*: "
        "the larger of that and the sum over the rows' segments of max_j |Δq_j| / v_j, the time "
        "along the rows at full speed with unlimited acceleration (a bound only for motions "
        "along the rows). *stops*: the rows turn back by more than 90° somewhere (a repaired "
        "path's zig-zag, or the second goal of a sequence); the motion must stop there and the "
        "bounds, blind to it, are loose. *spline recipe*: `toppra.SplineInterpolator` through "
        "the rows, default grid, no check (*failed*: toppra found no parameterisation)."
    )
    command = "sclerp-qp bench timing" + (" --quick" if quick else f" --cases {cases}")
    markdown = f"# Timed trajectories (toppra)\n\n`{command}`\n\n{table}\n\n{note}\n"
    payload = {"command": command, "toppra": version("toppra"), "load_average_1min": load}
    json_text = json.dumps({**payload, "cases": record}, indent=2) + "\n"
    write_report(out_dir, "bench_timing", markdown, json_text)
    print(table)
    print()
    print(note)
    return table
