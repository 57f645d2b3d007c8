"""The report of ``bench plan``: the table, the targets met and missed, the path repair's
before-and-after, the forced deviations, and the run's header."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import datetime, timezone

import numpy as np

from ...robot import bundled as robots
from . import _table
from ._report import machine
from .cases import Case
from .runners import BASELINE, COLUMNS
from .scoring import CaseResult, ColumnSummary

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


def excursions(summaries: Sequence[ColumnSummary]) -> str:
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


def repair_lines(cases: Sequence[Case], outcomes: Sequence[dict[str, CaseResult]]) -> list[str]:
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
            for c, o in zip(cases, outcomes, strict=True)
            if c.arm == arm and c.set == "global"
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


def forced_lines(cases: Sequence[Case], outcomes: Sequence[dict[str, CaseResult]]) -> list[str]:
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
    for case, outcome in zip(cases, outcomes, strict=True):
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
                case.arm,
                case.set,
                str(case.index),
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
        *_unforced_lines(cases, outcomes),
    ]


def _unforced_lines(cases: Sequence[Case], outcomes: Sequence[dict[str, CaseResult]]) -> list[str]:
    """Per arm and set, how many cases are shown forced and the deviation of the others."""
    groups: dict[tuple[str, str], list[CaseResult]] = {}
    for case, outcome in zip(cases, outcomes, strict=True):
        r = outcome.get("qp (daqp)")
        if r is not None:
            groups.setdefault((case.arm, case.set), []).append(r)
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


def header(
    command: str, count: int, osqp_count: int, seconds: float, backend: str, workers: int
) -> list[str]:
    m = machine()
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
