"""``sclerp-qp bench batch``: plans per second of :func:`plan_many` on each backend.

The jobs are the ``global`` and ``local`` cases of ``bench plan`` for the Baxter arm, planned
with ``qp`` (daqp). Each backend runs them with 1 and 2 workers; its wall time includes starting
the workers (the process pool, or the Ray actors; a local Ray itself is started once, before, and
its start-up is reported apart). The process pool is then given the same batch again on the
workers it kept (loky's reusable pool). Every run is checked against the serial one: same rows,
statuses and figures but ``seconds``.

The overheads that decide how far it scales are measured apart: the pickled robot, job and
result (bytes, time to pickle and unpickle), and the cost per job of each backend with jobs that do
nothing (what the driver spends to hand a job out and take its result back). From these and the
per-job cost the file projects a 64-core Ray cluster.
"""

from __future__ import annotations

import dataclasses
import os
import pickle
import sys
import time
from collections.abc import Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ...errors import InvalidInputError
from ...planning.backends import (
    BACKENDS,
    RAY_MAX_CHUNK,
    RAY_TASKS_PER_ACTOR,
    cpu_count,
    map_jobs,
    shutdown_pool,
)
from ...planning.batch import Outcome, plan_many
from ...robot import bundled as robots
from ...robot.robot import Robot
from . import _table
from ._report import machine, write_report
from .cases import SETS, make_cases

ARM = "baxter"
"""The arm of the jobs."""

WORKERS = (1, 2)
"""The worker counts compared (the machine has two cores)."""

NOOP_JOBS = 500
"""Jobs that do nothing, to measure each backend's cost per job: the slope of the wall time over
batches of ``workers``, this many and twice as many no-op jobs (the fastest of :data:`REPEATS`
runs each)."""

REPEATS = 3
"""Runs of each no-op batch; the fastest counts."""

CLUSTER_CPUS = 64
"""The Ray cluster of the projection."""

QUICK_CASES = 4
"""Jobs with ``quick=True``."""

BENCH_PLAN_CASES, BENCH_PLAN_MINUTES, BENCH_PLAN_CORES = 800, 15.0, 2
"""``bench plan``'s full run as the README reports it: 800 cases, ~15 min on 2 shared cores."""


class Run(NamedTuple):
    """One batch: a backend, its workers and how it went.

    Attributes:
        backend: ``"serial"``, ``"process"`` or ``"ray"``.
        workers: Worker processes or Ray actors.
        jobs: Jobs planned.
        seconds: Wall time of the ``plan_many`` call, starting the workers included.
        again: Wall time of the same call once more on the workers the process pool kept (None
            for the other backends).
        startup: Wall time of a batch of one job that does nothing per worker, on workers
            started for it (s).
        per_job: Wall time per job of jobs that do nothing (s; see :data:`NOOP_JOBS`).
        identical: The results equal the serial run's (all but ``seconds``).
        planning: The sum of the results' ``seconds``: wall time spent inside ``plan``.
    """

    backend: str
    workers: int
    jobs: int
    seconds: float
    again: float | None
    startup: float
    per_job: float
    identical: bool
    planning: float

    @property
    def concurrency(self) -> float | None:
        """Plans running at once on average: planning time / (wall - start-up)."""
        running = self.seconds - self.startup
        return self.planning / running if running > 0.0 else None

    @property
    def throughput(self) -> float:
        """Plans per second, starting the workers included."""
        return self.jobs / self.seconds

    @property
    def steady(self) -> float | None:
        """Plans per second once the workers run, jobs / (wall - start-up); None if the
        start-up took longer than the whole batch (it is measured apart, and jitters)."""
        running = self.seconds - self.startup
        return self.jobs / running if running > 0.0 else None


class Transfer(NamedTuple):
    """What one pickled object costs: its size and the time to pickle and unpickle it."""

    what: str
    bytes: int
    dump_us: float
    load_us: float


def run(out_dir: str | Path = "out", cases: int = 96, quick: bool = False) -> str:
    """Run the batch benchmark, print its tables and write ``bench_batch.md``.

    Args:
        out_dir: The folder to write into.
        cases: Jobs per run, half ``global`` and half ``local`` (at least 2).
        quick: :data:`QUICK_CASES` jobs and fewer no-op jobs, for a smoke test.

    Returns:
        The throughput table.
    """
    if cases < 2:
        raise InvalidInputError(f"cases must be >= 2, got {cases}")
    count = QUICK_CASES if quick else cases
    command = "sclerp-qp bench batch " + ("--quick" if quick else f"--cases {cases}")
    noop, repeats = (20, 1) if quick else (NOOP_JOBS, REPEATS)
    t0 = time.perf_counter()
    load = os.getloadavg()[0]
    robot = robots.get(ARM)
    jobs = _jobs(robot, count)
    ray, ray_start = _start_ray()
    backends = [b for b in BACKENDS if b != "ray" or ray is not None]
    try:
        reference = plan_many(robot, jobs, backend="serial")
        per_plan = [r.seconds for r in reference]
        runs = []
        for backend in backends:
            for workers in (1,) if backend == "serial" else WORKERS:
                _note(f"{backend} with {workers} worker(s)", t0)
                runs.append(_run(robot, jobs, reference, backend, workers, noop, repeats))
    finally:
        if ray is not None:
            ray.shutdown()
    transfers = _transfers(robot, jobs[0], reference[0])
    seconds = time.perf_counter() - t0
    table = throughput_table(runs)
    text = "\n".join(
        [
            *_header(command, count, noop, repeats, seconds, ray_start, (load, os.getloadavg()[0])),
            "",
            table,
            "",
            *_reading(runs),
            "## Serialisation (measured)",
            "",
            transfer_table(transfers),
            "",
            *_projection(runs, per_plan, transfers),
            "",
        ]
    )
    write_report(out_dir, "bench_batch", text, None)
    print(text)
    return table


def _jobs(robot: Robot, count: int) -> list[tuple]:
    half = (count + 1) // 2
    cases = make_cases(robot, ARM, SETS[0], half) + make_cases(robot, ARM, SETS[1], count - half)
    return [(c.q_start, c.T_goal) for c in cases]


def _start_ray():
    """``(ray, seconds to start a local Ray)``, or ``(None, None)`` without Ray."""
    try:
        import ray
    except ImportError:
        return None, None
    t = time.perf_counter()
    ray.init(num_cpus=max(WORKERS), include_dashboard=False, log_to_driver=False)
    return ray, time.perf_counter() - t


def _noop(context: object, job: object) -> object:
    return job


def _noop_failed(context: object, job: object, exc: BaseException) -> object:
    return exc


def _run(
    robot: Robot,
    jobs: list[tuple],
    reference: list[Outcome],
    backend: str,
    workers: int,
    noop: int,
    repeats: int,
) -> Run:
    pool = backend == "process"
    if pool:
        shutdown_pool()
    t = time.perf_counter()
    results = plan_many(robot, jobs, workers=workers, backend=backend)
    seconds = time.perf_counter() - t
    identical = all(same_result(a, b) for a, b in zip(reference, results, strict=True))
    again = None
    if pool:
        t = time.perf_counter()
        kept = plan_many(robot, jobs, workers=workers, backend=backend)
        again = time.perf_counter() - t
        identical = identical and all(
            same_result(a, b) for a, b in zip(reference, kept, strict=True)
        )
    # The fastest of a few runs per size; the slope between the two sizes is the cost per job,
    # which the start-up (and its jitter) does not enter. A slope lost in the noise falls back
    # to the time per job of the larger batch. The start-up is a batch of one job per worker on
    # workers started for it.
    startup = min(
        _noop_seconds(robot, workers, backend, workers, fresh=True) for _ in range(repeats)
    )
    times = [
        min(_noop_seconds(robot, k, backend, workers) for _ in range(repeats))
        for k in (noop, 2 * noop)
    ]
    per_job = (times[1] - times[0]) / noop
    if per_job <= 0.0:
        per_job = times[1] / (2 * noop)
    planning = sum(r.seconds for r in _flat(results))
    return Run(backend, workers, len(jobs), seconds, again, startup, per_job, identical, planning)


def _flat(results: Sequence[Outcome]) -> list:
    return [r for o in results for r in (o if isinstance(o, list) else [o])]


def _noop_seconds(
    robot: Robot, jobs: int, backend: str, workers: int, fresh: bool = False
) -> float:
    """Wall time of a batch of ``jobs`` jobs that do nothing (``fresh``: on a process pool whose
    workers start for it)."""
    if fresh and backend == "process":
        shutdown_pool()
    t = time.perf_counter()
    map_jobs(_noop, robot, list(range(jobs)), _noop_failed, backend, workers)
    return time.perf_counter() - t


def same_result(a: Outcome, b: Outcome) -> bool:
    """Every field of two results (or lists of them) equal, except ``seconds``."""
    if isinstance(a, list) or isinstance(b, list):
        return (
            isinstance(a, list)
            and isinstance(b, list)
            and len(a) == len(b)
            and all(same_result(x, y) for x, y in zip(a, b, strict=True))
        )
    for field in dataclasses.fields(a):
        if field.name == "seconds":
            continue
        x, y = getattr(a, field.name), getattr(b, field.name)
        if isinstance(x, np.ndarray):
            if not np.array_equal(x, y, equal_nan=True):
                return False
        elif x != y:
            return False
    return True


def _transfers(robot: Robot, job: tuple, result: Outcome) -> list[Transfer]:
    return [
        _transfer("the robot (once per worker; unpickling rebuilds the model)", robot),
        _transfer("a job (q_start, T_goal)", job),
        _transfer(f"a result ({result.rows} rows)", result),
    ]


def _transfer(what: str, obj: object, repeat: int = 50) -> Transfer:
    data = pickle.dumps(obj)
    t = time.perf_counter()
    for _ in range(repeat):
        pickle.dumps(obj)
    dump = (time.perf_counter() - t) / repeat
    t = time.perf_counter()
    for _ in range(repeat):
        pickle.loads(data)
    load = (time.perf_counter() - t) / repeat
    return Transfer(what, len(data), dump * 1e6, load * 1e6)


# --- output -------------------------------------------------------------------------------------

RUN_COLUMNS = (
    "backend",
    "workers",
    "jobs",
    "wall (s)",
    "again, pool kept (s)",
    "plans / s",
    "vs serial",
    "steady plans / s",
    "plans at once",
    "ms / plan",
    "start-up (s)",
    "overhead / job (ms)",
    "identical to serial",
)


def throughput_table(runs: Sequence[Run]) -> str:
    """One line per backend and worker count."""
    serial = next(r for r in runs if r.backend == "serial")
    rows = [
        [
            r.backend,
            str(r.workers),
            str(r.jobs),
            f"{r.seconds:.2f}",
            "—" if r.again is None else f"{r.again:.2f}",
            f"{r.throughput:.1f}",
            f"{r.throughput / serial.throughput:.2f}x",
            "—" if r.steady is None else f"{r.steady:.1f}",
            "—" if _at_once(r, serial) is None else f"{_at_once(r, serial):.2f}",
            f"{r.planning / r.jobs * 1e3:.1f}",
            f"{r.startup:.2f}",
            f"{r.per_job * 1e3:.2f}",
            "yes" if r.identical else "NO",
        ]
        for r in runs
    ]
    return _table.markdown_table(RUN_COLUMNS, rows, text_columns=1)


def _reading(runs: Sequence[Run]) -> list[str]:
    """How to read the table: plans at once, and how much longer each plan took."""
    serial = next(r for r in runs if r.backend == "serial")
    lines = []
    for r in runs:
        at_once = _at_once(r, serial)
        if r.workers < 2 or at_once is None or r.steady is None:
            continue
        slowdown = (r.planning / r.jobs) / (serial.planning / serial.jobs)
        lines.append(
            f"- {r.backend}, {r.workers} workers: {at_once:.2f} plans ran at once, each taking "
            f"{slowdown:.2f}x its serial time (the other processes on the machine held the "
            f"cores), hence {r.steady / serial.steady:.2f}x the serial plans per second once "
            "running. On idle cores a plan keeps its serial time and the speed-up approaches "
            "the plans at once."
        )
    return [*lines, ""] if lines else []


def _at_once(run: Run, serial: Run) -> float | None:
    """Plans running at once, relative to the serial run (1 there by definition)."""
    if run.concurrency is None or not serial.concurrency:
        return None
    return run.concurrency / serial.concurrency


def transfer_table(transfers: Sequence[Transfer]) -> str:
    """One line per pickled object."""
    rows = [[t.what, str(t.bytes), f"{t.dump_us:.0f}", f"{t.load_us:.0f}"] for t in transfers]
    return _table.markdown_table(("object", "bytes", "pickle (µs)", "unpickle (µs)"), rows, 1)


def _projection(runs: Sequence[Run], per_plan: Sequence[float], transfers: Sequence[Transfer]):
    mean = float(np.mean(per_plan))
    ray = [r for r in runs if r.backend == "ray"]
    lines = ["## A 64-core Ray cluster, on paper", ""]
    if not ray:
        return [*lines, "Ray is not installed (`pip install 'sclerp_qp[ray]'`): no projection."]
    driver = max(max(r.per_job for r in ray), 1e-6)
    startup = max(r.startup for r in ray)
    ideal = CLUSTER_CPUS / mean
    capped = min(ideal, 1.0 / driver)
    robot_bytes, job_bytes, result_bytes = (t.bytes for t in transfers)
    bench_case = BENCH_PLAN_MINUTES * 60.0 * BENCH_PLAN_CORES / BENCH_PLAN_CASES
    lines += [
        f"- Per-job cost: {mean * 1e3:.0f} ms mean (median {np.median(per_plan) * 1e3:.0f} ms, "
        f"max {max(per_plan) * 1e3:.0f} ms) over these jobs, serial.",
        f"- Ray's cost per job, measured with jobs that do nothing (calls of up to "
        f"{RAY_MAX_CHUNK} jobs): {driver * 1e3:.2f} ms, {100.0 * driver / mean:.1f}% of a job; "
        "an upper bound for the driver's share, as the driver and the actors shared two busy "
        f"cores here. Starting {max(WORKERS)} actors: {startup:.2f} s.",
        f"- Data: the robot ({robot_bytes} bytes pickled; unpickling rebuilds the model in "
        f"{transfers[0].load_us / 1e3:.1f} ms) goes once into Ray's object store and once to "
        f"each actor; a job is {job_bytes} bytes, a result {result_bytes} bytes: at full speed "
        f"~{result_bytes * capped / 1e6:.1f} MB/s flow back to the driver.",
        f"- {CLUSTER_CPUS} actors at {mean * 1e3:.0f} ms a job plan ~{ideal:.0f} plans/s; the "
        f"driver hands out at least ~{1.0 / driver:.0f} jobs/s, so ~{capped:.0f} plans/s, "
        f"~{capped * mean:.0f}x one core: 10 000 such plans in ~{10_000 / capped:.0f} s plus "
        "the start-up, if the nodes' cores are as fast as these. The driver's cost is per "
        f"call: calls of more than {RAY_MAX_CHUNK} jobs would raise its rate for shorter jobs.",
        f"- `bench plan` ({BENCH_PLAN_CASES} cases in ~{BENCH_PLAN_MINUTES} min on "
        f"{BENCH_PLAN_CORES} cores: ~{bench_case:.1f} s of one core a case for its four "
        f"columns) would take ~{BENCH_PLAN_CASES * bench_case / CLUSTER_CPUS:.0f} s on "
        f"{CLUSTER_CPUS} cores plus the start-up (`--workers {CLUSTER_CPUS} --backend ray "
        "--address auto`); its slowest case sets a floor.",
        "- Not measured here: the network between nodes (a few ms a round trip, hidden by "
        f"keeping {RAY_TASKS_PER_ACTOR} calls queued per actor) and starting the cluster.",
    ]
    return lines


def _header(
    command: str,
    count: int,
    noop: int,
    repeats: int,
    seconds: float,
    ray_start: float | None,
    load: tuple[float, float],
) -> list[str]:
    m = machine()
    ray = "Ray not installed" if ray_start is None else f"local Ray started in {ray_start:.1f} s"
    return [
        "# Batch planning benchmark",
        "",
        f"`{command}` — {datetime.now(timezone.utc):%Y-%m-%d}, "
        f"{m['cpu']}, {cpu_count()} CPUs usable; {ray}; {seconds:.0f} s in all.",
        "",
        f"{count} jobs: the first `global` and `local` cases of `bench plan` on the {ARM} arm, "
        "qp (daqp). *wall*: the `plan_many` call, starting the workers included (a local Ray is "
        "started once, before). *again, pool kept*: the same call once more, on the workers the "
        "process pool kept. *start-up*: a batch of one no-op job per worker, on workers started "
        f"for it. *overhead / job*: the slope of the wall time between batches of {noop} and "
        f"{2 * noop} no-op jobs, fastest of {repeats} runs each (Ray: in calls of up to "
        f"{RAY_MAX_CHUNK} jobs). *steady*: jobs / (wall - start-up). "
        "*plans at once*: the plans' own wall times (`PlanResult.seconds`) summed over (wall - "
        "start-up), relative to the serial run's (whose time outside `seconds`, e.g. the "
        "evaluation by FK, this discounts); *ms / plan*: their mean, which grows when other "
        "processes take the cores. "
        "*identical*: rows, statuses and every figure but `seconds` equal the serial run's.",
        "",
        f"The machine was shared with other jobs while this ran (load average {load[0]:.1f} "
        f"before, {load[1]:.1f} after, on {cpu_count()} cores): two workers compete with them "
        "for the same two cores, so compare the ratios, not the absolute plans per second.",
    ]


def _note(message: str, t0: float) -> None:
    print(f"[bench batch {time.perf_counter() - t0:6.1f} s] {message}", file=sys.stderr)
