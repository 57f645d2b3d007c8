"""Writing planned paths to disk: one CSV per method and move, a JSON summary, a text table.

The layout of an output folder ``DIR`` (the same for ``sclerp-qp door`` and ``sclerp-qp plan``)::

    DIR/summary.json              the table's numbers, the goals, the hinge check
    DIR/<method>/<move>.csv       one row per step: joint values (rad or m), then the end
                                  effector's x, y, z (m) and qw, qx, qy, qz in the world frame
    DIR/<method>/<move>_timed.csv the timed trajectory sampled every dt: t (s), then the joint
                                  positions, velocities (<joint>_vel) and accelerations
                                  (<joint>_acc)
    DIR/<method>/path.png         plots, see :mod:`sclerp_qp.apps.plots`

The folder is checked and read by :mod:`.folder`. Every file is written atomically
(:mod:`.atomic`) and ``summary.json`` last, listing the files of this run.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from .. import __version__
from .._checks import as_transforms
from ..errors import InvalidInputError
from ..planning.result import PlanResult, Status
from . import plots
from .atomic import atomic_path, write_text
from .folder import GENERATOR, Previous, remove_stale
from .timed import TimedMove

POSE_COLUMNS = ("x", "y", "z", "qw", "qx", "qy", "qz")
"""The end-effector columns that follow the joint columns in every CSV."""


REACHED_STATUSES = (Status.REACHED, Status.JOINT_LIMITS_VIOLATED, Status.DEVIATION_EXCEEDED)
"""The statuses whose last row reaches the goal (the table's *reached* column)."""


@dataclass(frozen=True)
class MoveSummary:
    """One row of the results table: how one method did on one move.

    Attributes:
        method: ``"qp"`` or ``"pinv"``.
        move: The move's name (``approach``, ``twist``, ``open``, or ``goal1``...).
        rows: Rows of the joint path.
        reached: The last row reaches the goal (status ``reached`` or ``joint_limits_violated``).
        status: The planner's status.
        success: Reached, inside the limits, no jump (``PlanResult.success``).
        final_position_error: |p_last - p_goal| (m).
        final_orientation_error: Angle of R_last^T R_goal (rad).
        max_limit_violation: Largest excursion outside the joint limits (rad or m).
        max_deviation_position: Largest distance of a row from the screw path (m).
        max_deviation_orientation: Largest angle of a row from the screw path (rad).
        repair: What the planner did where the screw path could not be followed.
        ms: Planning time (milliseconds).
        csv: The CSV file, relative to the output folder.
        duration: The move's duration on its timed trajectory (s), nan if not timed.
        t_start: When the move starts on that trajectory (s; 0 unless moves are timed through).
        timed_csv: The timed CSV, relative to the output folder ("" if not timed).
        timing_warning: The trajectory's warning (rows outside the limits), else "".
        message: The planner's sentence on what happened (``PlanResult.message``).
        min_clearance: The smallest robot-obstacle distance along the path (m), None without
            obstacles.
        closest_pair: The robot geom and the obstacle that came closest, None without obstacles.
    """

    method: str
    move: str
    rows: int
    reached: bool
    status: str
    success: bool
    final_position_error: float
    final_orientation_error: float
    max_limit_violation: float
    max_deviation_position: float
    max_deviation_orientation: float
    repair: str
    ms: float
    csv: str
    duration: float = math.nan
    t_start: float = 0.0
    timed_csv: str = ""
    timing_warning: str = ""
    message: str = ""
    min_clearance: float | None = None
    closest_pair: tuple[str, str] | None = None

    @classmethod
    def of(cls, method: str, move: str, result: PlanResult, csv_path: str) -> MoveSummary:
        """Summarise ``result``, the plan of ``move`` by ``method``."""
        return cls(
            method=method,
            move=move,
            rows=result.rows,
            reached=result.status in REACHED_STATUSES,
            status=str(result.status),
            success=bool(result.success),
            final_position_error=float(result.final_position_error),
            final_orientation_error=float(result.final_orientation_error),
            max_limit_violation=float(result.max_limit_violation),
            max_deviation_position=float(result.max_deviation_position),
            max_deviation_orientation=float(result.max_deviation_orientation),
            repair=result.repair,
            ms=1e3 * float(result.seconds),
            csv=csv_path,
            message=result.message,
            min_clearance=None if result.min_clearance is None else float(result.min_clearance),
            closest_pair=None if result.closest_pair is None else tuple(result.closest_pair),
        )


class CsvPath(NamedTuple):
    """A joint path read back from a CSV written by :func:`write_csv`.

    Attributes:
        names: The joint names, in joint order.
        q: (N, n) joint values.
        pose: (N, 7) end-effector x, y, z, qw, qx, qy, qz.
    """

    names: tuple[str, ...]
    q: NDArray[np.float64]
    pose: NDArray[np.float64]


def pose_columns(poses: NDArray) -> NDArray[np.float64]:
    """The (N, 7) rows x, y, z, qw, qx, qy, qz of (N, 4, 4) poses ``T_world_ee``.

    The quaternion's sign is kept continuous along the path (the first has qw >= 0).
    """
    poses = as_transforms(poses, "poses").reshape(-1, 4, 4)
    out = np.empty((len(poses), 7))
    out[:, :3] = poses[:, :3, 3]
    for i, T in enumerate(poses):
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(T[:3, :3]).ravel())
        previous = out[i - 1, 3:] if i else np.array([1.0, 0.0, 0.0, 0.0])
        out[i, 3:] = -quat if quat @ previous < 0.0 else quat
    return out


def write_csv(path: Path, names: Sequence[str], result: PlanResult) -> Path:
    """Write ``result`` as a CSV: joint columns named by ``names``, then :data:`POSE_COLUMNS`."""
    q = np.asarray(result.q, dtype=float)
    if q.ndim != 2 or q.shape[1] != len(names):
        raise InvalidInputError(f"q must have shape (N, {len(names)}), got {q.shape}")
    table = np.hstack([q, pose_columns(result.poses)])
    with atomic_path(path) as temp, temp.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([*names, *POSE_COLUMNS])
        writer.writerows([[f"{v:.10g}" for v in row] for row in table])
    return path


def read_csv(path: str | Path) -> CsvPath:
    """Read back a CSV written by :func:`write_csv`."""
    with Path(path).open(newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], np.array(rows[1:], dtype=float).reshape(-1, len(rows[0]))
    if tuple(header[-7:]) != POSE_COLUMNS:
        raise InvalidInputError(f"{path}: the last columns must be {', '.join(POSE_COLUMNS)}")
    return CsvPath(tuple(header[:-7]), body[:, :-7], body[:, -7:])


def write_paths(
    out_dir: Path,
    names: Sequence[str],
    moves: Sequence[str],
    results: Mapping[str, Sequence[PlanResult]],
) -> tuple[MoveSummary, ...]:
    """Write ``DIR/<method>/<move>.csv`` for every method and move and summarise each.

    Args:
        out_dir: The output folder (see :func:`prepare_out_dir`).
        names: The joint names.
        moves: The move names, in order.
        results: For each method, one :class:`PlanResult` per move.
    """
    summaries = []
    for method, plans in results.items():
        for move, result in zip(moves, plans, strict=True):
            relative = f"{method}/{move}.csv"
            write_csv(out_dir / relative, names, result)
            summaries.append(MoveSummary.of(method, move, result, relative))
    return tuple(summaries)


def write_figures(
    out_dir: Path,
    robot,
    moves: Sequence[str],
    results: Mapping[str, Sequence[PlanResult]],
    title: str = "",
    obstacles: Sequence = (),
) -> tuple[Path, ...]:
    """Write ``DIR/<method>/path.png`` (with ``obstacles`` drawn) and ``joints.png`` per method,
    and ``DIR/comparison.png`` when more than one method ran."""
    files = []
    for method, plans in results.items():
        name = f"{title}: {method}" if title else method
        files.append(
            plots.save(
                plots.path_figure(robot, plans, moves, f"{name}, end-effector path", obstacles),
                out_dir / method / "path.png",
            )
        )
        files.append(
            plots.save(
                plots.joints_figure(robot, plans, moves, f"{name}, joints (limits shaded)"),
                out_dir / method / "joints.png",
            )
        )
    if len(results) > 1:
        label = " against ".join(results)
        fig = plots.comparison_figure(
            robot, results, moves, f"{title}: {label}" if title else label
        )
        files.append(plots.save(fig, out_dir / "comparison.png"))
    return tuple(files)


def timed_columns(names: Sequence[str]) -> list[str]:
    """The header of a timed CSV: ``t``, the joints, ``<joint>_vel``, ``<joint>_acc``."""
    return ["t", *names, *(f"{n}_vel" for n in names), *(f"{n}_acc" for n in names)]


def write_timed_csv(path: Path, names: Sequence[str], move: TimedMove, dt: float) -> Path:
    """Write ``move`` sampled every ``dt`` s (:data:`timed_columns`; SI units)."""
    t, q, qd, qdd = move.sample(dt)
    with atomic_path(path) as temp, temp.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(timed_columns(names))
        table = np.column_stack([t, q, qd, qdd]) + 0.0  # no "-0"
        writer.writerows([[f"{v:.10g}" for v in row] for row in table])
    return path


def read_timed_csv(path: str | Path) -> tuple[tuple[str, ...], NDArray, NDArray, NDArray, NDArray]:
    """Read back a CSV written by :func:`write_timed_csv`: ``(names, t, q, qd, qdd)``."""
    with Path(path).open(newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], np.array(rows[1:], dtype=float).reshape(-1, len(rows[0]))
    n = (len(header) - 1) // 3
    if header[0] != "t" or header != timed_columns(header[1 : n + 1]):
        raise InvalidInputError(f"{path}: not a timed CSV (t, joints, <joint>_vel, <joint>_acc)")
    return (
        tuple(header[1 : n + 1]),
        body[:, 0],
        body[:, 1 : n + 1],
        body[:, n + 1 : 2 * n + 1],
        body[:, 2 * n + 1 :],
    )


def write_timed(
    out_dir: Path,
    robot,
    moves: Sequence[str],
    timed: Mapping[str, Sequence[TimedMove]],
    summaries: Sequence[MoveSummary],
    dt: float,
    title: str = "",
) -> tuple[tuple[MoveSummary, ...], tuple[Path, ...]]:
    """Write ``DIR/<method>/<move>_timed.csv`` and ``DIR/<method>/joints_timed.png``.

    Returns:
        The summaries with each move's duration, start, timed CSV and warning filled in, and
        the files written.
    """
    files, rows = [], []
    by_key = {(s.method, s.move): s for s in summaries}
    for method, parts in timed.items():
        for move, part in zip(moves, parts, strict=True):
            relative = f"{method}/{move}_timed.csv"
            files.append(write_timed_csv(out_dir / relative, robot.names, part, dt))
            rows.append(
                replace(
                    by_key[(method, move)],
                    duration=part.duration,
                    t_start=part.start,
                    timed_csv=relative,
                    timing_warning=part.warning,
                )
            )
        name = f"{title}: {method}" if title else method
        fig = plots.timed_figure(robot, parts, moves, f"{name}, timed joints (limits shaded)")
        files.append(plots.save(fig, out_dir / method / "joints_timed.png"))
    timed_keys = {(s.method, s.move) for s in rows}
    rows += [s for s in summaries if (s.method, s.move) not in timed_keys]
    order = {(s.method, s.move): i for i, s in enumerate(summaries)}
    rows.sort(key=lambda s: order[(s.method, s.move)])
    return tuple(rows), tuple(files)


def write_summary(
    out_dir: Path,
    summaries: Sequence[MoveSummary],
    files: Sequence[Path] = (),
    previous: Previous | None = None,
    **extra: Any,
) -> Path:
    """Write ``DIR/summary.json`` last: the table's rows, the files written, ``extra`` entries.

    Args:
        out_dir: The output folder.
        summaries: The table's rows.
        files: Every file this run wrote; listed (relative) as ``files``.
        previous: What the folder held before (:func:`~sclerp_qp.apps.folder.read_previous`):
            files the earlier summary listed that this run did not rewrite are removed, files an
            interrupted run left are listed as ``stale`` (:func:`~.folder.remove_stale`).
        **extra: Further JSON-serialisable entries.
    """
    written = sorted({Path(f).relative_to(out_dir).as_posix() for f in files} - {"summary.json"})
    stale = [] if previous is None else remove_stale(out_dir, previous, set(written))
    payload = {
        "generator": GENERATOR,
        "version": __version__,
        **extra,
        "moves": [_finite(asdict(s)) for s in summaries],
        "files": written,
        "stale": stale,
    }
    return write_text(out_dir / "summary.json", json.dumps(payload, indent=2) + "\n")


def _finite(d: dict[str, Any]) -> dict[str, Any]:
    return {k: None if isinstance(v, float) and not math.isfinite(v) else v for k, v in d.items()}


def format_table(
    summaries: Sequence[MoveSummary], gaps: Mapping[tuple[str, str], float] | None = None
) -> str:
    """The results as a fixed-width text table, one line per method and move.

    A clearance column (mm) appears when the moves were checked against obstacles; each line
    ends with the planner's message.

    Args:
        summaries: The rows.
        gaps: Optional largest hand-to-handle gap (m) per ``(method, move)``, in its own column.
    """
    head = (
        f"{'method':<6} {'move':<9} {'rows':>5} {'reached':>7} {'status':<21} "
        f"{'pos err mm':>10} {'rot err deg':>11} {'limit viol':>10} {'dev mm':>8} "
        f"{'dev deg':>7} {'ms':>8}"
    )
    timed = any(math.isfinite(s.duration) for s in summaries)
    if timed:
        head += f" {'time s':>7}"
    if gaps is not None:
        head += f" {'gap mm':>7}"
    clearance = any(s.min_clearance is not None for s in summaries)
    if clearance:
        head += f" {'clear mm':>8}"
    head += "  message"
    lines = [head, "-" * len(head)]
    for s in summaries:
        line = (
            f"{s.method:<6} {s.move:<9} {s.rows:>5} {'yes' if s.reached else 'no':>7} "
            f"{s.status:<21} {1e3 * s.final_position_error:>10.3f} "
            f"{math.degrees(s.final_orientation_error):>11.3f} {s.max_limit_violation:>10.4f} "
            f"{1e3 * s.max_deviation_position:>8.2f} "
            f"{math.degrees(s.max_deviation_orientation):>7.2f} {s.ms:>8.1f}"
        )
        if timed:
            line += f" {s.duration:>7.3f}" if math.isfinite(s.duration) else f" {'-':>7}"
        if gaps is not None:
            gap = gaps.get((s.method, s.move))
            line += f" {'-' if gap is None else f'{1e3 * gap:.3f}':>7}"
        if clearance:
            c = s.min_clearance
            line += f" {'-' if c is None else f'{1e3 * c:.2f}':>8}"
        lines.append(f"{line}  {s.message}")
    return "\n".join(lines)
