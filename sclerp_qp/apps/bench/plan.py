"""``sclerp-qp bench plan``: pinv, qp (daqp), qp (osqp) and the stock mink loop on random cases.

The cases are :mod:`.cases`' (``global`` and ``local`` moves of every bundled arm), the columns
:mod:`.runners`', each path judged by forward kinematics from its rows (:mod:`.scoring`) and
reported by :mod:`.plan_report`.

All columns of one case run back to back in one process, so that the time ratios compare the same
cases under the same load. With ``workers > 1`` the cases run in parallel
(:func:`~sclerp_qp.planning.backends.map_jobs` on a process pool or Ray); every figure but the
times is the same as in a serial run.
"""

from __future__ import annotations

import json
import time
import warnings
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import NamedTuple

from ...errors import InvalidInputError
from ...planning.backends import check_backend, map_jobs
from ...robot import bundled as robots
from ...robot.robot import Robot
from ._progress import CaseBar
from ._report import git_version, machine, write_report
from .cases import SETS, Case, make_cases
from .plan_report import (
    excursions,
    forced_lines,
    markdown_table,
    repair_lines,
    target_lines,
)
from .plan_report import header as header_lines
from .runners import BASELINE, COLUMNS, RUNNERS
from .scoring import (
    LIMIT_TOLERANCE,
    MAX_STEP,
    ORIENTATION_TOLERANCE,
    POSITION_TOLERANCE,
    CaseResult,
    ColumnSummary,
    lost,
    score,
    summarize,
)

OSQP_CASES = 100
"""qp (osqp) runs on at most the first this many cases of each arm and set: an OSQP solve costs
about 1 ms (against ~30 us for daqp). With fewer cases than the others the table adds qp (daqp)
on the same cases (:data:`SAME_CASES`), so that the two solvers compare."""

SAME_CASES = "qp (daqp), osqp's cases"
"""The label of qp (daqp) restricted to the cases qp (osqp) ran."""

QUICK_CASES = 5
"""Cases per arm and set with ``quick=True`` (at most)."""


@dataclass(frozen=True)
class Failure:
    """A case a column did not succeed on, for the JSON record."""

    arm: str
    set: str
    case: int
    column: str
    result: CaseResult


def run(
    out_dir: str | Path = "out",
    cases: int = 100,
    quick: bool = False,
    workers: int = 1,
    backend: str = "serial",
    address: str | None = None,
) -> str:
    """Run the benchmark, print its table, write ``benchmark.md`` and ``benchmark.json``.

    Args:
        out_dir: The folder to write into (created if missing).
        cases: Cases per arm and set.
        quick: At most :data:`QUICK_CASES` cases per arm and set, for a smoke test.
        workers: Cases planned at once (worker processes or Ray actors).
        backend: ``"serial"``, ``"process"`` or ``"ray"`` (see
            :func:`~sclerp_qp.planning.backends.map_jobs`).
        address: The Ray cluster to join (``backend="ray"``).

    Returns:
        The markdown table.
    """
    count = min(cases, QUICK_CASES) if quick else cases
    if count < 1:
        raise InvalidInputError(f"cases must be >= 1, got {cases}")
    check_backend(backend, workers, address)
    osqp_count = min(count, OSQP_CASES)
    command = f"sclerp-qp bench plan --out {out_dir} --cases {cases}" + (" --quick" * quick)
    if backend != "serial" or workers != 1:
        command += f" --workers {workers} --backend {backend}"
    t0 = time.perf_counter()
    arms = {arm: robots.get(arm) for arm in robots.BUNDLED}
    jobs = [
        _Job(case, osqp=case.index < osqp_count)
        for arm, robot in arms.items()
        for case_set in SETS
        for case in make_cases(robot, arm, case_set, count)
    ]

    bar = CaseBar("bench plan", len(jobs))

    def progress(done: int, total: int) -> None:
        bar.step("cases")
        if done % 10 == 0 or done == total:
            bar.log(f"{done}/{total} cases")

    outcomes = map_jobs(_run_case, arms, jobs, _lost_case, backend, workers, progress, address)
    bar.close()
    cases = [job.case for job in jobs]
    summaries: list[ColumnSummary] = []
    failures: list[Failure] = []
    for arm in arms:
        for case_set in SETS:
            results: dict[str, list[CaseResult]] = {c: [] for c in COLUMNS}
            for job, outcome in zip(jobs, outcomes, strict=True):
                if (job.case.arm, job.case.set) != (arm, case_set):
                    continue
                for column, result in outcome.items():
                    results[column].append(result)
                    if not result.success:
                        failures.append(Failure(arm, case_set, job.case.index, column, result))
            baseline = [r.seconds for r in results[BASELINE]]
            summaries += [summarize(arm, case_set, c, results[c], baseline) for c in COLUMNS]
            if osqp_count < count:
                daqp = results["qp (daqp)"][:osqp_count]
                summaries.append(summarize(arm, case_set, SAME_CASES, daqp, baseline))
    seconds = time.perf_counter() - t0
    table = markdown_table(summaries)
    header = header_lines(command, count, osqp_count, seconds, backend, workers)
    notes = excursions(summaries)
    text = "\n".join(
        [
            *header,
            "",
            table,
            "",
            notes,
            "",
            *target_lines(summaries),
            "",
            *repair_lines(cases, outcomes),
            "",
            *forced_lines(cases, outcomes),
            "",
        ]
    )
    record = {
        "command": command,
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "machine": machine(),
        "git": git_version(),
        "backend": backend,
        "workers": workers,
        "cases_per_arm_and_set": count,
        "osqp_cases_per_arm_and_set": osqp_count,
        "seconds": round(seconds, 1),
        "criteria": {
            "position_tolerance_m": POSITION_TOLERANCE,
            "orientation_tolerance_rad": ORIENTATION_TOLERANCE,
            "max_step": MAX_STEP,
            "limit_tolerance": LIMIT_TOLERANCE,
        },
        "summary": [asdict(s) for s in summaries],
        "failures": _FAILURES,
    }
    rows = ",\n  ".join(
        json.dumps(
            {"arm": f.arm, "set": f.set, "case": f.case, "column": f.column}
            | _rounded(asdict(f.result))
        )
        for f in failures
    )
    text_json = json.dumps(record, indent=1).replace(json.dumps(_FAILURES), f"[\n  {rows}\n ]")
    write_report(out_dir, "benchmark", text, text_json + "\n")
    print(text)
    return table


class _Job(NamedTuple):
    """One case to run, and whether qp (osqp) runs on it."""

    case: Case
    osqp: bool


def _run_case(arms: dict[str, Robot], job: _Job) -> dict[str, CaseResult]:
    """Every column on one case, back to back (in a worker with ``workers > 1``)."""
    robot = arms[job.case.arm]
    out = {}
    with warnings.catch_warnings():
        # qpsolvers converts mink's dense matrices for OSQP and says so at every solve.
        warnings.filterwarnings("ignore", module=r"qpsolvers")
        warnings.filterwarnings("ignore", message=r".*OSQP.*")
        for column in COLUMNS:
            if column == "qp (osqp)" and not job.osqp:
                continue
            run = RUNNERS[column](robot, job.case.q_start, job.case.T_goal)
            out[column] = score(robot, job.case, run)
    return out


def _lost_case(arms: dict[str, Robot], job: _Job, exc: BaseException) -> dict[str, CaseResult]:
    """A case whose run raised (or whose worker died): a failure in every column it had."""
    return {c: lost(exc) for c in COLUMNS if job.osqp or c != "qp (osqp)"}


_FAILURES = "<one line per failed case>"


def _rounded(fields: dict) -> dict:
    """Floats to 4 significant digits: the JSON's failure list stays small and readable."""
    return {k: float(f"{v:.4g}") if isinstance(v, float) else v for k, v in fields.items()}
