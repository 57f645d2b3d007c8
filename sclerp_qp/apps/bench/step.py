"""``sclerp-qp bench step``: microseconds per row QP, mink's ``solve_ik`` against RowQP.

Per bundled arm, :data:`STATES` random rows (fixed seed): ``q`` uniform inside the limits, a
target ``T_target = FK(clip(q + u))`` with ``u ~ N(0, 0.1)`` per joint, and the planner's box:
the joint limits (mink's ``ConfigurationLimit``, gain 1) intersected with a per-joint step drawn
in [0.02, 0.2] (mink's ``VelocityLimit``, ``dt = 1``). Every method solves the same rows, each
from ``q`` (the kinematics at ``q`` included):

- ``mink solve_ik``: ``Configuration.update``, ``FrameTask`` target, ``solve_ik`` with
  ``FrameTask``, ``DampingTask``, ``ConfigurationLimit`` and ``VelocityLimit`` (daqp);
- ``RowQP, mink objects``: RowQP summing the same mink tasks' objectives itself (``fast=False``);
- ``RowQP`` (the default row) and ``RowQP + posture`` (a posture reference given);
- ``floor``: the kinematics alone (MuJoCo FK and the Jacobian, ``Robot.kinematics``).

The rows are timed in chunks of :data:`CHUNK` over :data:`REPEATS` passes; a method's figure is
the median over the chunks of the mean time of a row (and the fastest chunk: on a shared machine
another process's time slice inflates a share of the chunks). All methods of an arm run back to
back, so the ratios compare the same rows under the same load. The largest ``|dq - v_mink|``
over the rows (mink solved to DAQP's feasibility tolerance 1e-12) is printed beside each RowQP
figure, so a fast wrong answer cannot pass unnoticed.
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable
from importlib.metadata import version
from pathlib import Path
from typing import NamedTuple

import mink
import numpy as np
from numpy.typing import NDArray

from ...ik.row_qp import RowQP
from ...ik.weights import QpWeights
from ...robot import bundled as robots
from ...robot.robot import Robot
from ._report import write_report
from ._table import markdown_table

STATES = 200
"""Rows per arm."""

REPEATS = 7
"""Timed passes over the rows."""

CHUNK = 10
"""Rows timed together: short enough that another process's time slice spoils few chunks."""

GOAL_US = 20.0
"""The target for the default row (µs)."""

SEED = 11


class Row(NamedTuple):
    """One random row: the configuration, the target, the step, the box and mink's step limit."""

    q: NDArray
    T_target: NDArray
    step: NDArray
    lo: NDArray
    hi: NDArray
    speed: mink.VelocityLimit


class Timing(NamedTuple):
    """One cell of the table.

    Attributes:
        arm: The arm.
        method: What was timed.
        us_per_row: Median over the chunks of the mean time of one row (µs).
        best_us_per_row: The fastest chunk's mean time of one row (µs).
        max_deviation: Largest ``|dq - v_mink|`` over the rows (rad or m), or None.
    """

    arm: str
    method: str
    us_per_row: float
    best_us_per_row: float
    max_deviation: float | None


def _rows(robot: Robot, rng: np.random.Generator, count: int) -> list[Row]:
    rows = []
    for _ in range(count):
        q = rng.uniform(robot.lower, robot.upper)
        T = robot.fk(np.clip(q + rng.normal(0.0, 0.1, robot.n), robot.lower, robot.upper))
        step = rng.uniform(0.02, 0.2, robot.n)
        lo, hi = np.maximum(robot.lower - q, -step), np.minimum(robot.upper - q, step)
        speed = mink.VelocityLimit(robot.model, dict(zip(robot.names, step, strict=True)))
        rows.append(Row(q, T, step, lo, hi, speed))
    return rows


def _chunk_us(solve: Callable[[Row], object], rows: list[Row], repeats: int) -> NDArray:
    """Mean µs a row of every chunk of :data:`CHUNK` rows, over ``repeats`` passes."""
    times = []
    for _ in range(repeats):
        for k in range(0, len(rows), CHUNK):
            chunk = rows[k : k + CHUNK]
            start = time.perf_counter()
            for row in chunk:
                solve(row)
            times.append((time.perf_counter() - start) / len(chunk))
    return np.array(times) * 1e6


def _arm(name: str, robot: Robot, count: int, repeats: int) -> list[Timing]:
    rows = _rows(robot, np.random.default_rng(SEED), count)
    weights = QpWeights()
    posture = np.full(robot.n, 0.01)
    config = mink.Configuration(robot.model)
    frame = mink.FrameTask(robot.ee_site, "site", weights.position, weights.orientation)
    tasks = [frame, mink.DampingTask(robot.model, np.sqrt(weights.damping))]
    joint_limit = mink.ConfigurationLimit(robot.model, gain=1.0)

    def mink_row(r: Row, **solver_options: float) -> NDArray:
        config.update(robot.qpos(r.q))
        frame.set_target(mink.SE3.from_matrix(r.T_target))
        limits = [joint_limit, r.speed]
        return mink.solve_ik(
            config, tasks, 1.0, "daqp", damping=0.0, limits=limits, **solver_options
        )

    fast, slow = RowQP(robot, weights), RowQP(robot, weights, fast=False)

    methods: list[tuple[str, Callable[[Row], object], bool]] = [
        ("mink solve_ik", mink_row, False),
        ("RowQP, mink objects", lambda r: slow.solve(r.q, r.T_target, r.lo, r.hi), True),
        ("RowQP (default row)", lambda r: fast.solve(r.q, r.T_target, r.lo, r.hi), True),
        (
            "RowQP + posture",
            lambda r: fast.solve(r.q, r.T_target, r.lo, r.hi, posture),
            False,
        ),
        ("floor: FK + Jacobian", lambda r: robot.kinematics(r.q), False),
    ]
    # DAQP's default feasibility tolerance (1e-6) lets mink's box rows be violated by that much.
    reference = [mink_row(r, primal_tol=1e-12)[robot.dof_adr] for r in rows]
    timings = []
    for method, solve, compare in methods:
        deviation = None
        if compare:
            got = [solve(r) for r in rows]
            deviation = max(float(np.abs(g - v).max()) for g, v in zip(got, reference, strict=True))
        chunks = _chunk_us(solve, rows, repeats)
        timings.append(
            Timing(name, method, float(np.median(chunks)), float(chunks.min()), deviation)
        )
    return timings


def run(out_dir: str | Path = "out", quick: bool = False) -> str:
    """Time the row QPs of every bundled arm, print a table, write ``bench_step.md`` / ``.json``.

    Args:
        out_dir: Folder for the result files (created if missing).
        quick: Fewer rows and passes, for a smoke test.

    Returns:
        The markdown table.
    """
    count, repeats = (20, 2) if quick else (STATES, REPEATS)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    timings: list[Timing] = []
    for name in ("baxter", "panda", "ur5e", "scara"):
        timings += _arm(name, robots.get(name), count, repeats)

    rows = []
    for t in timings:
        mink_us = next(u.us_per_row for u in timings if u.arm == t.arm)
        deviation = "–" if t.max_deviation is None else f"{t.max_deviation:.1e}"
        rows.append(
            [
                t.arm,
                t.method,
                f"{t.us_per_row:.1f}",
                f"{t.best_us_per_row:.1f}",
                f"{mink_us / t.us_per_row:.1f}×",
                deviation,
            ]
        )
    columns = (
        "arm",
        "method",
        "µs a row (median)",
        "µs a row (best)",
        "speed-up vs solve_ik",
        "max |dq − v_mink|",
    )
    table = markdown_table(columns, rows, text_columns=2)
    default = [t.us_per_row for t in timings if t.method == "RowQP (default row)"]
    floor = [t.us_per_row for t in timings if t.method.startswith("floor")]
    note = (
        f"{count} random rows an arm (seed {SEED}), {repeats} passes timed in chunks of {CHUNK} "
        "rows: the median and the fastest chunk. The default row "
        f"(RowQP, no user tasks or limits) takes {min(default):.1f}–{max(default):.1f} µs "
        f"(goal <= {GOAL_US:.0f} µs), the FK + Jacobian floor {min(floor):.1f}–"
        f"{max(floor):.1f} µs. numpy {np.__version__}, mink {version('mink')}, "
        f"daqp {version('daqp')}, Python {platform.python_version()}, {platform.machine()}, "
        f"{os.cpu_count()} CPUs shared, 1-min load average {load:.2f} at the start of the run"
        f"{' (quick run)' if quick else ''}."
    )

    command = "sclerp-qp bench step" + (" --quick" if quick else "")
    record = {
        "command": command,
        "quick": quick,
        "states": count,
        "repeats": repeats,
        "seed": SEED,
        "numpy": np.__version__,
        "mink": version("mink"),
        "daqp": version("daqp"),
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "load_average_1min": load,
        "rows": [t._asdict() for t in timings],
    }
    markdown = f"# Microseconds per row QP\n\n`{command}`\n\n{table}\n\n{note}\n"
    write_report(out_dir, "bench_step", markdown, json.dumps(record, indent=2) + "\n")
    print(table)
    print()
    print(note)
    return table
