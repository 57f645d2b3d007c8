"""Benchmark: ScLERP poses per second, single and batched, against mink's ``SE3.interpolate``.

Run with ``sclerp-qp bench screw``. Every method samples the same screw motion between two random
poses; the table reports the best of several repeats (wall clock, one thread) and the largest
difference from mink over the batch, so a fast wrong answer cannot pass unnoticed.
"""

from __future__ import annotations

import json
import os
import platform
import timeit
from collections.abc import Callable
from importlib.metadata import version
from pathlib import Path
from typing import NamedTuple

import mink
import numpy as np

from ...geometry.screw import ScrewMotion, sclerp
from ._report import write_report
from ._table import markdown_table

BATCH = 1000
"""Number of ``tau`` values in one batched call."""


class Timing(NamedTuple):
    """One row of the table.

    Attributes:
        method: What was called.
        poses_per_call: Poses one call returns.
        seconds_per_call: Best wall-clock time of one call (s).
    """

    method: str
    poses_per_call: int
    seconds_per_call: float

    @property
    def poses_per_second(self) -> float:
        """Throughput."""
        return self.poses_per_call / self.seconds_per_call


def _best_seconds(call: Callable[[], object], min_time: float, repeat: int) -> float:
    """Best time of one call over ``repeat`` rounds, each at least ``min_time`` seconds long."""
    timer = timeit.Timer(call)
    number, _ = timer.autorange()
    number = max(1, int(number * min_time / 0.2))
    return min(timer.repeat(repeat=repeat, number=number)) / number


def _random_pose(rng: np.random.Generator) -> mink.SE3:
    q = rng.normal(size=4)
    return mink.SE3(np.concatenate([q / np.linalg.norm(q), rng.uniform(-1.0, 1.0, 3)]))


def run(out_dir: str | Path = "out", quick: bool = False) -> str:
    """Time ScLERP against mink, print a markdown table, write ``bench_screw.md`` and ``.json``.

    Args:
        out_dir: Folder for the two result files (created if missing).
        quick: Fewer and shorter repeats, for a smoke test.

    Returns:
        The markdown table.
    """
    rng = np.random.default_rng(0)
    g_start, g_goal = _random_pose(rng), _random_pose(rng)
    T_start, T_goal = g_start.as_matrix(), g_goal.as_matrix()
    motion = ScrewMotion.between(T_start, T_goal)
    taus = np.linspace(0.0, 1.0, BATCH)

    def mink_loop() -> list[mink.SE3]:
        return [g_start.interpolate(g_goal, float(t)) for t in taus]

    cases: list[tuple[str, int, Callable[[], object]]] = [
        ("`mink.SE3.interpolate` (one call)", 1, lambda: g_start.interpolate(g_goal, 0.3)),
        (f"Python loop of `mink.SE3.interpolate`, {BATCH} tau", BATCH, mink_loop),
        ("`sclerp(T_start, T_goal, tau)` (checked)", 1, lambda: sclerp(T_start, T_goal, 0.3)),
        (
            "`ScrewMotion.between(T_start, T_goal)` (checked, once a motion)",
            0,
            lambda: ScrewMotion.between(T_start, T_goal),
        ),
        ("`ScrewMotion.at(tau)`", 1, lambda: motion.at(0.3)),
        (
            f"`sclerp(T_start, T_goal, taus)`, {BATCH} tau",
            BATCH,
            lambda: sclerp(T_start, T_goal, taus),
        ),
        (f"`ScrewMotion.at(taus)`, {BATCH} tau", BATCH, lambda: motion.at(taus)),
    ]
    min_time, repeat = (0.02, 2) if quick else (0.2, 5)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    timings = [Timing(m, n, _best_seconds(call, min_time, repeat)) for m, n, call in cases]

    reference = np.stack([g.as_matrix() for g in mink_loop()])
    deviation = float(np.abs(motion.at(taus) - reference).max())
    baseline = timings[1].seconds_per_call / BATCH

    rows = []
    for t in timings:
        rate = f"{t.poses_per_second:,.0f}" if t.poses_per_call else "–"
        speed = (
            f"{baseline * t.poses_per_call / t.seconds_per_call:.1f}×" if t.poses_per_call else "–"
        )
        calls = str(t.poses_per_call or "–")
        rows.append([t.method, calls, f"{t.seconds_per_call * 1e6:,.1f}", rate, speed])
    columns = ("method", "poses a call", "µs a call", "poses / s", "speed-up vs mink loop")
    table = markdown_table(columns, rows, text_columns=1)
    note = (
        f"Largest |T_sclerp − T_mink| over the {BATCH} poses: {deviation:.1e}. "
        f"numpy {np.__version__}, mink {version('mink')}, Python {platform.python_version()}, "
        f"{platform.machine()}, {os.cpu_count()} CPUs, 1-min load average {load:.2f} "
        f"at the start of the run{' (quick run)' if quick else ''}."
    )

    command = "sclerp-qp bench screw" + (" --quick" if quick else "")
    record = {
        "command": command,
        "quick": quick,
        "batch": BATCH,
        "max_deviation_from_mink": deviation,
        "numpy": np.__version__,
        "mink": version("mink"),
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "load_average_1min": load,
        "rows": [
            {**t._asdict(), "poses_per_second": t.poses_per_second if t.poses_per_call else None}
            for t in timings
        ],
    }
    markdown = f"# ScLERP poses per second\n\n`{command}`\n\n{table}\n\n{note}\n"
    write_report(out_dir, "bench_screw", markdown, json.dumps(record, indent=2) + "\n")
    print(table)
    print()
    print(note)
    return table
