"""``sclerp-qp bench plan``: pinv, qp (daqp), qp (osqp) and the stock mink loop on random cases.

Cases, per bundled arm and fixed seeds: ``q_start`` uniform inside the limits with 5% margins, and
a goal ``T_goal = FK(q_other)``, where ``q_other`` is

- ``global``: another configuration drawn like ``q_start``;
- ``local``: ``clip(q_start + u)`` into the limits, ``u`` uniform in [-0.5, 0.5] per joint (rad,
  or m for a prismatic joint): the everyday short move.

Every case is drawn from its own stream, so the first k cases are the same whatever the count.

Every figure is recomputed from the rows by forward kinematics (:func:`~sclerp_qp.planning.evaluate.
evaluate_path`); no planner's own claim is taken. A case succeeds if the last row is within
1e-4 m and 1e-3 rad of the goal, every row is inside the limits (to :data:`LIMIT_TOLERANCE`) and
no joint moves more than 0.1 (rad or m) between rows. The deviation is a case's largest distance
of a row from the screw path, over every case of a column (successful or not).

All columns of one case run back to back in one process, so that the time ratios compare the same
cases under the same load. With ``workers > 1`` the cases run in parallel
(:func:`~sclerp_qp.planning.backends.map_jobs` on a process pool or Ray); every figure but the
times is the same as in a serial run.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import time
import warnings
import zlib
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...errors import InvalidInputError
from ...planning.backends import check_backend, map_jobs
from ...planning.evaluate import PathMetrics, combined_screw_deviation, evaluate_path
from ...planning.planner import plan
from ...robot import bundled as robots
from ...robot.robot import Robot
from . import _table
from ._progress import CaseBar
from ._report import write_report
from .stock_mink import stock_mink_path

SETS = ("global", "local")
"""The case sets: a goal anywhere in the workspace, or a short move."""

ROW_REPAIRS = ("null_space", "damped", "blend", "joint_space")
"""The repairs of the planner before the whole-path repair (``repairs=ROW_REPAIRS``)."""

COLUMNS = ("pinv", "qp (daqp)", "qp (row repairs)", "qp (osqp)", "mink loop")
"""The planners compared, in table order; ``qp (row repairs)`` is qp (daqp) without the ``path``
repair, the planner as it was before it (the before-and-after of the global moves)."""

BASELINE = "mink loop"
"""The column the time ratios divide by."""

SEED = 2024
"""Root seed of every case stream."""

MARGIN = 0.05
"""Margin inside the limits for random configurations, as a fraction of each joint's range."""

LOCAL_OFFSET = 0.5
"""Half-width of the uniform joint offset of a ``local`` goal (rad or m)."""

POSITION_TOLERANCE = 1e-4
"""Final position error of a success (m)."""

ORIENTATION_TOLERANCE = 1e-3
"""Final orientation error of a success (rad)."""

MAX_STEP = 0.1
"""Largest joint move between rows of a success (rad or m)."""

LIMIT_TOLERANCE = 1e-9
"""A row counts as outside the limits beyond this excursion (rad or m)."""

OSQP_CASES = 100
"""qp (osqp) runs on at most the first this many cases of each arm and set: an OSQP solve costs
about 1 ms (against ~30 us for daqp). With fewer cases than the others the table adds qp (daqp)
on the same cases (:data:`SAME_CASES`), so that the two solvers compare."""

SAME_CASES = "qp (daqp), osqp's cases"
"""The label of qp (daqp) restricted to the cases qp (osqp) ran."""

QUICK_CASES = 5
"""Cases per arm and set with ``quick=True`` (at most)."""


class Case(NamedTuple):
    """One benchmark case.

    Attributes:
        arm: The bundled arm's name.
        set: ``"global"`` or ``"local"``.
        index: The case's number within its arm and set.
        q_start: The start configuration.
        q_goal: The configuration whose end-effector pose is the goal.
        T_goal: ``FK(q_goal)``, the goal pose ``T_world_ee``.
    """

    arm: str
    set: str
    index: int
    q_start: NDArray[np.float64]
    q_goal: NDArray[np.float64]
    T_goal: NDArray[np.float64]


@dataclass(frozen=True)
class CaseResult:
    """How one column did on one case, by forward kinematics from its rows.

    Attributes:
        success: Reached within tolerance, inside the limits, no jump.
        claimed: The planner's own ``res.success`` (None for the stock loop, which claims none).
        status: The planner's status, or ``"ran"`` / ``"qp_failed"`` for the stock loop.
        outside_limits: Some row leaves the limits by more than :data:`LIMIT_TOLERANCE`.
        final_position_error: m.
        final_orientation_error: rad.
        max_limit_violation: rad or m.
        max_joint_step: rad or m.
        deviation_position: Largest distance of a row from the screw path (m).
        deviation_orientation: Largest angle of a row from the screw path (rad).
        seconds: Wall-clock time of the call.
        rows: Rows of the path.
        deviation_combined: Largest combined distance of a row from the screw path, position +
            0.1 m/rad orientation at the jointly nearest point (m-eq).
        repair: The planner's repair (``"none"`` for the stock loop and pinv).
        forced: ``(tau_from, tau_to, distance m-eq)`` of ``res.screw_leaves_reach``, or None.
        branch_exit: ``(tau, joint name)`` of ``res.screw_branch_exit``, or None.
    """

    success: bool
    claimed: bool | None
    status: str
    outside_limits: bool
    final_position_error: float
    final_orientation_error: float
    max_limit_violation: float
    max_joint_step: float
    deviation_position: float
    deviation_orientation: float
    seconds: float
    rows: int
    deviation_combined: float = float("nan")
    repair: str = "none"
    forced: tuple[float, float, float] | None = None
    branch_exit: tuple[float, str] | None = None

    @property
    def false_claim(self) -> bool:
        """The planner claims success but the check by forward kinematics fails."""
        return bool(self.claimed) and not self.success


@dataclass(frozen=True)
class ColumnSummary:
    """One line of the table: a column's figures over the cases of one arm and set.

    Attributes:
        arm: The arm.
        set: The case set.
        column: The planner (one of :data:`COLUMNS`).
        cases: Cases run.
        success: Cases that succeed (by FK).
        false_claims: Cases where ``res.success`` is True but the FK check fails.
        outside_limits: Cases with a row outside the limits.
        max_limit_violation: The largest excursion of a row outside the limits (rad or m).
        deviation_mm_median: Median of the cases' position deviation (mm).
        deviation_mm_p90: 90th percentile of the position deviation (mm).
        deviation_rad_median: Median of the cases' orientation deviation (rad).
        deviation_rad_p90: 90th percentile of the orientation deviation (rad).
        combined_mm_median: Median of the cases' combined deviation (mm-eq).
        combined_mm_p90: Its 90th percentile (mm-eq).
        ms_median: Median time per case (ms).
        rows_median: Median rows per case.
        time_ratio: Median over the cases of this column's time / the stock loop's time.
    """

    arm: str
    set: str
    column: str
    cases: int
    success: int
    false_claims: int
    outside_limits: int
    max_limit_violation: float
    deviation_mm_median: float
    deviation_mm_p90: float
    deviation_rad_median: float
    deviation_rad_p90: float
    combined_mm_median: float
    combined_mm_p90: float
    ms_median: float
    rows_median: float
    time_ratio: float

    @property
    def success_rate(self) -> float:
        """The fraction of cases that succeed."""
        return self.success / self.cases


class Run(NamedTuple):
    """What a column returns on one case (figures are recomputed from ``rows`` by :func:`score`).

    Attributes:
        rows: The joint path.
        claimed: The planner's own success, or None (the stock loop claims none).
        status: The planner's status.
        seconds: Wall-clock time of the call.
        repair: The repair the planner used.
        forced: ``res.screw_leaves_reach`` as ``(tau_from, tau_to, distance)``, or None.
        branch_exit: ``res.screw_branch_exit`` as ``(tau, joint name)``, or None.
    """

    rows: NDArray
    claimed: bool | None
    status: str
    seconds: float
    repair: str = "none"
    forced: tuple[float, float, float] | None = None
    branch_exit: tuple[float, str] | None = None


Runner = Callable[[Robot, NDArray, NDArray], Run]
"""A column: ``(robot, q_start, T_goal) -> Run``."""


def _planner(method: str, solver: str, **options: object) -> Runner:
    def run(robot: Robot, q_start: NDArray, T_goal: NDArray) -> Run:
        t0 = time.perf_counter()
        res = plan(robot, q_start, T_goal, method=method, solver=solver, **options)
        seconds = time.perf_counter() - t0
        f = res.screw_leaves_reach
        forced = None if f is None else (*f.tau_range, f.distance)
        e = res.screw_branch_exit
        exit_ = None if e is None else (e.tau, e.name)
        return Run(
            res.q, bool(res.success), str(res.status), seconds, str(res.repair), forced, exit_
        )

    return run


def _stock(robot: Robot, q_start: NDArray, T_goal: NDArray) -> Run:
    path = stock_mink_path(robot, q_start, T_goal, solver="daqp")
    return Run(path.q, None, "qp_failed" if path.failed else "ran", path.seconds)


RUNNERS: dict[str, Runner] = {
    "pinv": _planner("pinv", "daqp"),
    "qp (daqp)": _planner("qp", "daqp"),
    "qp (row repairs)": _planner("qp", "daqp", repairs=ROW_REPAIRS),
    "qp (osqp)": _planner("qp", "osqp"),
    "mink loop": _stock,
}


# --- cases ------------------------------------------------------------------------------------


def make_cases(robot: Robot, arm: str, case_set: str, count: int) -> list[Case]:
    """The first ``count`` cases of ``arm`` and ``case_set`` (see the module docstring)."""
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    margin = MARGIN * (hi - lo)
    stream = (SEED, zlib.crc32(arm.encode()), SETS.index(case_set))
    cases = []
    for i in range(count):
        rng = np.random.default_rng((*stream, i))
        q_start = rng.uniform(lo + margin, hi - margin)
        if case_set == "global":
            q_goal = rng.uniform(lo + margin, hi - margin)
        else:
            q_goal = np.clip(q_start + rng.uniform(-LOCAL_OFFSET, LOCAL_OFFSET, robot.n), lo, hi)
        cases.append(Case(arm, case_set, i, q_start, q_goal, robot.fk(q_goal)))
    return cases


# --- one case ---------------------------------------------------------------------------------


def score(robot: Robot, case: Case, run: Run) -> CaseResult:
    """Judge a path of ``case`` by forward kinematics from its rows."""
    rows = run.rows
    T_start = robot.fk(case.q_start)
    m: PathMetrics = evaluate_path(robot, rows, T_start, case.T_goal)
    success = (
        m.reached(POSITION_TOLERANCE, ORIENTATION_TOLERANCE)
        and m.max_limit_violation <= LIMIT_TOLERANCE
        and m.max_joint_step <= MAX_STEP + LIMIT_TOLERANCE
        and np.array_equal(rows[0], case.q_start)
    )
    return CaseResult(
        success=bool(success),
        claimed=run.claimed,
        status=run.status,
        outside_limits=m.max_limit_violation > LIMIT_TOLERANCE,
        final_position_error=m.final_position_error,
        final_orientation_error=m.final_orientation_error,
        max_limit_violation=m.max_limit_violation,
        max_joint_step=m.max_joint_step,
        deviation_position=m.max_deviation_position,
        deviation_orientation=m.max_deviation_orientation,
        seconds=run.seconds,
        rows=int(rows.shape[0]),
        deviation_combined=combined_screw_deviation(m.poses, T_start, case.T_goal),
        repair=run.repair,
        forced=run.forced,
        branch_exit=run.branch_exit,
    )


def summarize(
    arm: str, case_set: str, column: str, results: Sequence[CaseResult], baseline: Sequence[float]
) -> ColumnSummary:
    """The table line of ``column``; ``baseline`` holds the stock loop's seconds, case by case."""
    dev_p = np.array([r.deviation_position for r in results]) * 1e3
    dev_r = np.array([r.deviation_orientation for r in results])
    dev_c = np.array([r.deviation_combined for r in results]) * 1e3
    seconds = np.array([r.seconds for r in results])
    return ColumnSummary(
        arm=arm,
        set=case_set,
        column=column,
        cases=len(results),
        success=sum(r.success for r in results),
        false_claims=sum(r.false_claim for r in results),
        outside_limits=sum(r.outside_limits for r in results),
        max_limit_violation=max(r.max_limit_violation for r in results),
        deviation_mm_median=float(np.median(dev_p)),
        deviation_mm_p90=float(np.percentile(dev_p, 90)),
        deviation_rad_median=float(np.median(dev_r)),
        deviation_rad_p90=float(np.percentile(dev_r, 90)),
        combined_mm_median=float(np.median(dev_c)),
        combined_mm_p90=float(np.percentile(dev_c, 90)),
        ms_median=float(np.median(seconds) * 1e3),
        rows_median=float(np.median([r.rows for r in results])),
        time_ratio=float(np.median(seconds / np.asarray(baseline[: len(results)]))),
    )


# --- the run ----------------------------------------------------------------------------------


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
    header = _header(command, count, osqp_count, seconds, backend, workers)
    notes = _excursions(summaries)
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
            *repair_lines(jobs, outcomes),
            "",
            *forced_lines(jobs, outcomes),
            "",
        ]
    )
    record = {
        "command": command,
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "machine": _machine(),
        "git": _git_version(),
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
    nan = float("nan")
    lost = CaseResult(
        success=False,
        claimed=None,
        status=f"error: {type(exc).__name__}: {exc}",
        outside_limits=False,
        final_position_error=nan,
        final_orientation_error=nan,
        max_limit_violation=nan,
        max_joint_step=nan,
        deviation_position=nan,
        deviation_orientation=nan,
        seconds=nan,
        rows=0,
    )
    return {c: lost for c in COLUMNS if job.osqp or c != "qp (osqp)"}


_FAILURES = "<one line per failed case>"


def _rounded(fields: dict) -> dict:
    """Floats to 4 significant digits: the JSON's failure list stays small and readable."""
    return {k: float(f"{v:.4g}") if isinstance(v, float) else v for k, v in fields.items()}


# --- output -----------------------------------------------------------------------------------

TABLE_COLUMNS = (
    "arm",
    "set",
    "planner",
    "success",
    "false success",
    "outside limits",
    "dev. median (mm)",
    "dev. p90 (mm)",
    "dev. median (rad)",
    "dev. p90 (rad)",
    "comb. median (mm)",
    "comb. p90 (mm)",
    "ms / case",
    "rows / case",
    "time / mink",
)
"""The header of the markdown table."""


def markdown_table(summaries: Sequence[ColumnSummary]) -> str:
    """One line per arm, set and planner."""
    return _table.markdown_table(TABLE_COLUMNS, (_cells(s) for s in summaries))


def _cells(s: ColumnSummary) -> list[str]:
    return [
        s.arm,
        s.set,
        s.column,
        f"{s.success}/{s.cases} ({100.0 * s.success_rate:.0f}%)",
        "—" if s.column == BASELINE else str(s.false_claims),
        str(s.outside_limits),
        f"{s.deviation_mm_median:.3g}",
        f"{s.deviation_mm_p90:.3g}",
        f"{s.deviation_rad_median:.3g}",
        f"{s.deviation_rad_p90:.3g}",
        f"{s.combined_mm_median:.3g}",
        f"{s.combined_mm_p90:.3g}",
        f"{s.ms_median:.1f}",
        f"{s.rows_median:.0f}",
        "1" if s.column == BASELINE else f"{s.time_ratio:.2f}",
    ]


def _excursions(summaries: Sequence[ColumnSummary]) -> str:
    """A sentence: each planner's largest excursion outside the limits over every case."""
    worst: dict[str, float] = {}
    for s in summaries:
        if s.column in COLUMNS:
            worst[s.column] = max(worst.get(s.column, 0.0), s.max_limit_violation)
    parts = ", ".join(f"{c} {v:.3g}" for c, v in worst.items())
    return (
        f"Largest excursion of a row outside the limits over all cases (rad or m): {parts}. "
        "mink's ConfigurationLimit is a QP constraint, met to the solver's tolerance only "
        "(and mink's own check_limits tolerates 1e-6)."
    )


def target_lines(summaries: Sequence[ColumnSummary]) -> list[str]:
    """The issue's targets for the ``qp`` columns, met or missed, with the numbers.

    Global moves: median deviation <= 5 mm, p90 <= 100 mm and never above the stock loop's p90,
    combined median <= 10 mm-eq, time <= 1.0x the stock loop. Local moves: median <= 0.5 mm,
    p90 <= 2 mm, time <= 0.4x.
    """
    columns = (
        "arm",
        "set",
        "planner",
        "success >= 99%",
        "0 outside limits",
        "0 false success",
        "deviation",
        "time",
    )
    mink = {(s.arm, s.set): s for s in summaries if s.column == BASELINE}
    rows = []

    def mark(ok: bool, text: str) -> str:
        return f"{'met' if ok else 'MISSED'} ({text})"

    for s in summaries:
        if s.column not in ("qp (daqp)", "qp (osqp)"):
            continue
        if s.set == "local":
            dev_ok = s.deviation_mm_median <= 0.5 and s.deviation_mm_p90 <= 2.0
            dev = f"median {s.deviation_mm_median:.3g} <= 0.5 mm, p90 {s.deviation_mm_p90:.3g} <= 2"
            limit = 0.4
        else:
            p90_mink = mink[(s.arm, s.set)].deviation_mm_p90
            dev_ok = (
                s.deviation_mm_median <= 5.0
                and s.deviation_mm_p90 <= min(100.0, p90_mink)
                and s.combined_mm_median <= 10.0
            )
            dev = (
                f"median {s.deviation_mm_median:.3g} <= 5 mm, p90 {s.deviation_mm_p90:.3g} <= "
                f"100 and <= mink's {p90_mink:.3g}, combined median {s.combined_mm_median:.3g} "
                "<= 10"
            )
            limit = 1.0
        cells = [
            s.arm,
            s.set,
            s.column,
            mark(s.success_rate >= 0.99, f"{100.0 * s.success_rate:.0f}%"),
            mark(s.outside_limits == 0, str(s.outside_limits)),
            mark(s.false_claims == 0, str(s.false_claims)),
            mark(dev_ok, dev),
            mark(s.time_ratio <= limit, f"{s.time_ratio:.2f}x <= {limit}x mink"),
        ]
        rows.append(cells)
    table = _table.markdown_table(columns, rows, text_columns=len(columns))
    return ["## Targets (qp columns)", "", *table.splitlines()]


def repair_lines(jobs: Sequence[_Job], outcomes: Sequence[dict[str, CaseResult]]) -> list[str]:
    """Global moves before and after the path repair: ``qp (row repairs)`` against qp (daqp)."""
    columns = (
        "arm",
        "repaired cases",
        "dev. median / p90 (mm): rows only → with path",
        "comb. median / p90 (mm-eq): rows only → with path",
        "cases worse",
        "ms / case: rows only → with path",
    )
    table = []
    for arm in robots.BUNDLED:
        pairs = [
            (o["qp (row repairs)"], o["qp (daqp)"])
            for j, o in zip(jobs, outcomes, strict=True)
            if j.case.arm == arm and j.case.set == "global"
        ]
        if not pairs:
            continue
        before, after = zip(*pairs, strict=True)

        def stats(results: Sequence[CaseResult], field: str) -> str:
            v = np.array([getattr(r, field) for r in results]) * 1e3
            return f"{np.median(v):.3g} / {np.percentile(v, 90):.3g}"

        worse = sum(
            b.success and a.success and a.deviation_combined > b.deviation_combined + 1e-6
            for b, a in pairs
        )
        ms_b = np.median([r.seconds for r in before]) * 1e3
        ms_a = np.median([r.seconds for r in after]) * 1e3
        table.append(
            [
                arm,
                str(sum(r.repair != "none" for r in before)),
                f"{stats(before, 'deviation_position')} → {stats(after, 'deviation_position')}",
                f"{stats(before, 'deviation_combined')} → {stats(after, 'deviation_combined')}",
                str(worse),
                f"{ms_b:.0f} → {ms_a:.0f}",
            ]
        )
    text = _table.markdown_table(columns, table, text_columns=len(columns))
    return [
        "## Global moves: the row-by-row repairs against the path repair",
        "",
        "*rows only*: `repairs=ROW_REPAIRS` (null_space, damped, blend, joint_space), the planner "
        "before the path repair; *with path*: the default. *cases worse*: cases where the "
        "default's combined deviation exceeds the rows-only one (both succeeding).",
        "",
        *text.splitlines(),
    ]


def forced_lines(jobs: Sequence[_Job], outcomes: Sequence[dict[str, CaseResult]]) -> list[str]:
    """The qp (daqp) cases whose deviation is shown forced, and the deviation of the others."""
    columns = (
        "arm",
        "set",
        "case",
        "unreached tau range",
        "forced (mm-eq)",
        "branch exit (tau, joint)",
        "path's comb. dev. (mm-eq)",
    )
    table = []
    for job, outcome in zip(jobs, outcomes, strict=True):
        r = outcome.get("qp (daqp)")
        if r is None or (r.forced is None and r.branch_exit is None):
            continue
        reach = ["—", "—"]
        if r.forced is not None:
            a, b, distance = r.forced
            reach = [f"{a:.2f}–{b:.2f}", f"{distance * 1e3:.1f}"]
        exit_ = "—" if r.branch_exit is None else f"{r.branch_exit[0]:.2f}, {r.branch_exit[1]}"
        table.append(
            [
                job.case.arm,
                job.case.set,
                str(job.case.index),
                *reach,
                exit_,
                f"{r.deviation_combined * 1e3:.1f}",
            ]
        )
    text = _table.markdown_table(columns, table, text_columns=6) if table else "(none)"
    return [
        "## Forced deviation (qp (daqp))",
        "",
        "Cases whose deviation is shown forced by the limits. *unreached*: no configuration inside "
        "the limits was found reaching that stretch of the screw (`res.screw_leaves_reach`; "
        "*forced* is the distance of the closest pose found). *branch exit*: the arm has no "
        "redundancy for the motion and the only path along the screw from q_start takes that "
        "joint past its limit there (`res.screw_branch_exit`), so every path inside the limits "
        "leaves the screw, how far not shown.",
        "",
        *text.splitlines(),
        "",
        *_unforced_lines(jobs, outcomes),
    ]


def _unforced_lines(jobs: Sequence[_Job], outcomes: Sequence[dict[str, CaseResult]]) -> list[str]:
    """Per arm and set, how many cases are shown forced and the deviation of the others."""
    groups: dict[tuple[str, str], list[CaseResult]] = {}
    for job, outcome in zip(jobs, outcomes, strict=True):
        r = outcome.get("qp (daqp)")
        if r is not None:
            groups.setdefault((job.case.arm, job.case.set), []).append(r)
    table = []
    for (arm, case_set), results in groups.items():
        reach = sum(r.forced is not None for r in results)
        exits = sum(r.branch_exit is not None and r.forced is None for r in results)
        rest = [r for r in results if r.forced is None and r.branch_exit is None]
        dev = np.array([r.deviation_position for r in rest]) * 1e3
        comb = np.array([r.deviation_combined for r in rest]) * 1e3
        figures = (
            [f"{np.median(dev):.3g}", f"{np.percentile(dev, 90):.3g}", f"{np.median(comb):.3g}"]
            if rest
            else ["—"] * 3
        )
        table.append([arm, case_set, str(len(results)), str(reach), str(exits), str(len(rest))])
        table[-1] += figures
    columns = (
        "arm",
        "set",
        "cases",
        "unreached",
        "branch exit only",
        "not shown forced",
        "their dev. median (mm)",
        "their dev. p90 (mm)",
        "their comb. median (mm-eq)",
    )
    return [
        "Cases shown forced per arm and set, and the deviation of the cases not shown forced:",
        "",
        *_table.markdown_table(columns, table, text_columns=2).splitlines(),
    ]


def _header(
    command: str, count: int, osqp_count: int, seconds: float, backend: str, workers: int
) -> list[str]:
    m = _machine()
    versions = ", ".join(f"{k} {v}" for k, v in m["versions"].items())
    osqp = (
        f"; qp (osqp) on the first {osqp_count} of them (about 1 ms an OSQP solve)"
        if osqp_count < count
        else ""
    )
    return [
        "# Planner benchmark",
        "",
        f"`{command}` — {datetime.now(timezone.utc):%Y-%m-%d}, {m['cpu']}, {versions}; "
        f"{seconds / 60.0:.1f} min wall time, backend {backend}, {workers} worker(s).",
        "",
        f"{count} cases per arm and set{osqp}. `global`: q_start and another configuration "
        "uniform inside the limits (5% margins), goal = FK of the other; `local`: goal = FK of "
        "clip(q_start + U(-0.5, 0.5) per joint). Success by FK from the rows: final error "
        "<= 1e-4 m and <= 1e-3 rad, every row inside the limits (1e-9), no joint moving more than "
        "0.1 between rows. *false success*: res.success True but the FK check fails. *dev.*: a "
        "case's largest distance of a row from the screw path, median and p90 over all cases. "
        "*time / mink*: median over the cases of the time ratio to the stock mink loop. The stock "
        "mink loop: FrameTask (costs 1, 1), ConfigurationLimit, VelocityLimit from the robot's "
        "speeds with dt = 0.1 / max speed (the planner's per-row step bound), 100 ScLERP targets "
        "then 100 steps at the goal, one solve_ik (daqp, damping 1e-6) each, no repair.",
    ]


def _git_version() -> str:
    """``git describe --always --dirty`` of the working tree, or ``"unknown"``."""
    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty"],
            cwd=Path(__file__).parent,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip()


def _machine() -> dict:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = {}
    for package in ("numpy", "mujoco", "mink", "qpsolvers", "daqp", "osqp"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = "not installed"
    return {
        "cpu": f"{cpu} ({os.cpu_count()} cores)",
        "python": platform.python_version(),
        "platform": platform.platform(),
        "versions": versions,
    }
