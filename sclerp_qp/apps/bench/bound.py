r"""``sclerp-qp bench bound``: the SCARA's global moves against a certified lower bound.

``bench plan`` measures how far a path leaves the screw, not how far it *must*. For the bundled
SCARA the least possible position deviation of any path inside the limits can be bounded from
below exactly, so that a deviation the bench reports can be judged as forced or as the planner's.

The SCARA's position in the arm plane depends on the shoulder and the elbow alone (the quill
moves along z, the wrist turns about the tool axis):
``p_xy(q) = a_1 (cos q_1, sin q_1) + a_2 (cos(q_1 + q_2), sin(q_1 + q_2))``. A path's deviation
at a row (its distance to the nearest point of the screw path, as ``bench plan`` measures it) is
at least the distance ``d(p_xy)`` of its plane position to the screw's plane trace
``p_xy(T(tau))``, tau in [0, 1]. Grid the box of the two joints' limits with spacing h (``cells``
points a side) and let ``d_c`` be the distance of cell centre c's ``p_xy`` to the trace (its
nearest of :data:`SCREW_SAMPLES` samples). A continuous joint path inside the limits visits an
8-connected chain of cells from the start's cell to a goal cell (the cell of an inverse
kinematics solution of the goal's plane position inside the limits: there are at most two, one an
elbow sign), and at each it is within

.. math::

    s = (a_1 + 2 a_2) \, h / 2 + \delta / 2

of ``d_c`` (``|dp/dq_1| <= a_1 + a_2``, ``|dp/dq_2| = a_2``; δ the largest spacing of the trace's
samples). So with ``B`` the bottleneck of the grid, the least ``t`` for which ``{c : d_c <= t}``
joins the start's cell to a goal cell,

.. math::

    \text{deviation of any path inside the limits} \ge B - s .

This bound lets tau move freely, as the bench's measure does; it ignores the wrist (whose limit
can force an orientation detour) and z. It is tight where the plane motion decides: there the
planner's deviation lies about ``s`` above it. (The measure takes the rows only, which can pass a
forced point between two of them: in the test's case they fall 0.02 mm short, far less than s.)

Cases: the first ``--cases`` SCARA ``global`` cases of ``bench plan`` (the same seeds). The
planner (qp, daqp, defaults) and the stock mink loop run on each; every figure is recomputed by
forward kinematics (:func:`~sclerp_qp.apps.bench.scoring.score`). *at the bound*: the planner's
deviation is at most ``B + 1 mm``, the best the grid can tell; *below the bound*: a deviation
under ``B - s``, impossible if the bound and the measure are right (must be 0).
"""

from __future__ import annotations

import json
import math
import re
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage
from scipy.spatial import cKDTree

from ...errors import InvalidInputError
from ...geometry.screw import ScrewMotion
from ...robot import bundled as robots
from ...robot.robot import Robot
from ._progress import CaseBar
from ._report import bench_command, report_heading, run_record, write_report
from ._table import markdown_table
from .cases import make_cases
from .runners import RUNNERS
from .scoring import score

CELLS = 501
"""Grid points a side of the shoulder-elbow box (h = 0.01 rad for the SCARA's ±2.5 rad)."""

SCREW_SAMPLES = 4001
"""Samples of the screw's plane trace."""

AT_BOUND = 1e-3
"""A deviation within this of the grid's bottleneck ``B`` (m) is at the bound."""

QUICK_CASES = 10

_EIGHT = np.ones((3, 3), dtype=bool)


class PlanarBound(NamedTuple):
    """A certified lower bound on the position deviation of every path inside the limits.

    Attributes:
        bound: ``B - s`` (m), at least 0: no path from ``q_start`` to the goal inside the
            shoulder and elbow limits stays closer to the screw everywhere.
        bottleneck: ``B`` (m), the grid's bottleneck.
        slack: ``s`` (m), the grid's and the samples' resolution.
    """

    bound: float
    bottleneck: float
    slack: float


def planar_bound(
    robot: Robot, q_start: NDArray, T_goal: NDArray, cells: int = CELLS
) -> PlanarBound:
    """The lower bound (module docstring) for the SCARA's move from ``q_start`` to ``T_goal``.

    Args:
        robot: The bundled SCARA (its plane position must be the two-link model's).
        q_start: The start configuration (4,).
        T_goal: The goal pose ``T_world_ee`` (4, 4).
        cells: Grid points a side (>= 3).

    Raises:
        InvalidInputError: If ``robot`` is not the bundled SCARA's kinematics or ``cells < 3``.
    """
    if cells < 3:
        raise InvalidInputError(f"cells must be >= 3, got {cells}")
    a1, a2 = robots.SCARA_LINKS
    _check_planar(robot, a1, a2)
    lo, hi = robot.lower[:2], robot.upper[:2]
    q1, q2 = (np.linspace(lo[j], hi[j], cells) for j in range(2))
    h = float(max(q1[1] - q1[0], q2[1] - q2[0]))
    Q1, Q2 = np.meshgrid(q1, q2, indexing="ij")
    p = _plane_position(Q1, Q2, a1, a2)

    motion = ScrewMotion.between(robot.fk(q_start), T_goal)
    trace = motion.at(np.linspace(0.0, 1.0, SCREW_SAMPLES))[:, :2, 3]
    spacing = float(np.linalg.norm(np.diff(trace, axis=0), axis=1).max())
    slack = (a1 + 2.0 * a2) * h / 2.0 + spacing / 2.0
    d = cKDTree(trace).query(p.reshape(-1, 2))[0].reshape(cells, cells)

    start = _cell(q_start[:2], lo, h, cells)
    goal = np.zeros((cells, cells), dtype=bool)
    for q_goal in _two_link_ik(T_goal[:2, 3], a1, a2, lo, hi):
        goal[_cell(q_goal, lo, h, cells)] = True
    if not goal.any():
        raise InvalidInputError(
            "the goal's plane position is reached by no shoulder and elbow angles inside the limits"
        )

    def joined(t: float) -> bool:
        labels, _ = ndimage.label(d <= t, structure=_EIGHT)
        return labels[start] != 0 and bool(np.any(labels[goal] == labels[start]))

    values = np.unique(d)  # B is one of them: bisect on the sorted values
    i, j = int(np.searchsorted(values, max(d[start], d[goal].min()))), len(values) - 1
    while i < j:
        mid = (i + j) // 2
        i, j = (i, mid) if joined(float(values[mid])) else (mid + 1, j)
    B = float(values[j])
    return PlanarBound(max(0.0, B - slack), B, slack)


def _plane_position(q1: NDArray, q2: NDArray, a1: float, a2: float) -> NDArray:
    """``p_xy`` of the two-link arm, (..., 2)."""
    return np.stack(
        [a1 * np.cos(q1) + a2 * np.cos(q1 + q2), a1 * np.sin(q1) + a2 * np.sin(q1 + q2)], -1
    )


def _cell(q: NDArray, lo: NDArray, h: float, cells: int) -> tuple[int, int]:
    """The grid cell holding the shoulder and elbow angles ``q`` (2,)."""
    i, j = np.clip(np.rint((np.asarray(q) - lo) / h), 0, cells - 1).astype(int)
    return int(i), int(j)


def _two_link_ik(p: NDArray, a1: float, a2: float, lo: NDArray, hi: NDArray) -> list[NDArray]:
    """The shoulder and elbow angles (both elbow signs) that put the tool at ``p`` (2,), those
    inside ``[lo, hi]`` (the shoulder taken modulo 2 pi)."""
    c2 = (p @ p - a1 * a1 - a2 * a2) / (2.0 * a1 * a2)
    if abs(c2) > 1.0 + 1e-12:
        return []
    elbow = math.acos(min(1.0, max(-1.0, c2)))
    out = []
    for q2 in {elbow, -elbow}:
        q1 = math.atan2(p[1], p[0]) - math.atan2(a2 * math.sin(q2), a1 + a2 * math.cos(q2))
        q1 = lo[0] + (q1 - lo[0]) % (2.0 * math.pi)
        q = np.array([q1, q2])
        if np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12):
            out.append(q)
    return out


def _check_planar(robot: Robot, a1: float, a2: float) -> None:
    """Raise unless ``robot``'s plane position is the two-link model's (checked by FK)."""
    if robot.n != 4:
        raise InvalidInputError(
            f"the planar bound needs the bundled SCARA (4 joints), got {robot.n}"
        )
    rng = np.random.default_rng(0)
    for q in rng.uniform(robot.lower, robot.upper, (8, 4)):
        if not np.allclose(robot.fk(q)[:2, 3], _plane_position(q[0], q[1], a1, a2), atol=1e-9):
            raise InvalidInputError(
                "the planar bound needs the bundled SCARA: this robot's plane position is not "
                f"the two-link model's with links {robots.SCARA_LINKS} m"
            )


# --- the benchmark ----------------------------------------------------------------------------


@dataclass(frozen=True)
class CaseBound:
    """One case: the bound against the planner and the stock mink loop (m, mm-eq in the table).

    Attributes:
        case: The case's number in ``bench plan``'s SCARA global set.
        bound: The certified lower bound ``B - s`` (m).
        bottleneck: ``B`` (m).
        qp: The planner's position deviation (m), by FK.
        qp_combined: The planner's combined deviation (m-eq).
        qp_success: Whether the planner's path passed ``bench plan``'s check.
        branch_exit: The planner's ``screw_branch_exit`` joint, or None.
        mink: The stock mink loop's position deviation (m).
        mink_success: Whether its path passed the check.
    """

    case: int
    bound: float
    bottleneck: float
    qp: float
    qp_combined: float
    qp_success: bool
    branch_exit: str | None
    mink: float
    mink_success: bool


def run(out_dir: str | Path = "out", cases: int = 100, quick: bool = False) -> str:
    """Run the benchmark, write ``bench_bound.md`` and ``.json`` to ``out_dir``; the table."""
    count = QUICK_CASES if quick else cases
    if count < 1:
        raise InvalidInputError(f"cases must be >= 1, got {cases}")
    robot = robots.get("scara")
    bar = CaseBar("bench bound", count)
    t0 = time.perf_counter()
    rows = []
    for case in make_cases(robot, "scara", "global", count):
        ours, mink = (
            score(robot, case, RUNNERS[c](robot, case.q_start, case.T_goal))
            for c in ("qp (daqp)", "mink loop")
        )
        b = planar_bound(robot, case.q_start, case.T_goal)
        exit_ = ours.branch_exit[1] if ours.branch_exit else None
        rows.append(
            CaseBound(
                case.index,
                b.bound,
                b.bottleneck,
                ours.deviation_position,
                ours.deviation_combined,
                ours.success,
                exit_,
                mink.deviation_position,
                mink.success,
            )
        )
        bar.step("scara")
    bar.close()
    seconds = time.perf_counter() - t0
    table = markdown_table(SUMMARY_COLUMNS, [_summary_cells(rows)], text_columns=0)
    gaps = [r for r in rows if r.qp > r.bottleneck + AT_BOUND]
    gap_table = markdown_table(GAP_COLUMNS, [_gap_cells(r) for r in gaps], text_columns=1)
    command = bench_command("bound", cases, quick)
    heading = report_heading("SCARA global moves against a certified lower bound", command, seconds)
    markdown = (
        f"{heading}\n\n{_doc()}\n\n{table}\n\n"
        "Cases above the bound (the planner's deviation more than 1 mm over B):\n\n"
        f"{gap_table if gaps else 'none.'}\n"
    )
    record = run_record(
        command, cases=count, cells=CELLS, seconds=round(seconds, 1), rows=[asdict(r) for r in rows]
    )
    write_report(out_dir, "bench_bound", markdown, json.dumps(record, indent=2) + "\n")
    print(table)
    return table


SUMMARY_COLUMNS = (
    "cases", "bound median / p90 (mm)", "qp success", "qp dev. median / p90 (mm)",
    "qp at the bound", "qp below the bound", "mink success", "mink dev. median / p90 (mm)",
    "p90 on mink's successes: qp / mink (mm)",
)  # fmt: skip
GAP_COLUMNS = (
    "case", "bound (mm)", "qp dev. (mm)", "qp comb. dev. (mm-eq)", "branch exit",
)  # fmt: skip


def _mm(values: list[float]) -> str:
    v = np.array(values) * 1e3
    return f"{np.median(v):.3g} / {np.percentile(v, 90):.3g}"


def _summary_cells(rows: list[CaseBound]) -> list[str]:
    n = len(rows)
    at = sum(r.qp <= r.bottleneck + AT_BOUND for r in rows)
    below = sum(r.qp < r.bound for r in rows)
    return [
        str(n),
        _mm([r.bound for r in rows]),
        f"{sum(r.qp_success for r in rows)}/{n}",
        _mm([r.qp for r in rows]),
        f"{at}/{n}",
        str(below),
        f"{sum(r.mink_success for r in rows)}/{n}",
        _mm([r.mink for r in rows]),
        _p90_pair([r for r in rows if r.mink_success]),
    ]


def _p90_pair(rows: list[CaseBound]) -> str:
    if not rows:
        return "—"
    qp = np.percentile([r.qp * 1e3 for r in rows], 90)
    mink = np.percentile([r.mink * 1e3 for r in rows], 90)
    return f"{qp:.3g} / {mink:.3g}"


def _gap_cells(r: CaseBound) -> list[str]:
    return [
        str(r.case),
        f"{r.bound * 1e3:.1f}",
        f"{r.qp * 1e3:.1f}",
        f"{r.qp_combined * 1e3:.1f}",
        r.branch_exit or "—",
    ]


_BOUND_IN_WORDS = (
    "The bound: the SCARA's plane position depends on the shoulder and the elbow alone. Over a "
    "grid of the two joints' limits (spacing h), B is the least t for which the cells whose plane "
    "position lies within t of the screw's plane trace join the start's cell to a goal cell "
    "(8-connected); every path inside the limits then has a row at least B - s from the screw, "
    "s = (a1 + 2 a2) h / 2 + half the trace's sample spacing (about 4.75 mm here)."
)


def _doc() -> str:
    """The bound in words and the module docstring's last two paragraphs, one line each."""
    paragraphs = [" ".join(p.split()) for p in (__doc__ or "").split("\n\n")[-2:]]
    markdown = [re.sub(r":\w+:`~?[\w.]*?(\w+)`", r"`\1`", p.replace("``", "`")) for p in paragraphs]
    return "\n\n".join([_BOUND_IN_WORDS, *markdown])
