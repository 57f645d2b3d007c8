"""The one pipeline of the commands that plan: plan each method, time, write, render, summarise.

``sclerp-qp plan`` and ``sclerp-qp door`` (:func:`sclerp_qp.apps.door.run_door`) run the same
steps on their own moves: :func:`plan_methods` plans the moves with every method, each move
starting where the last ended; :func:`write_outputs` then times the paths with toppra and writes
the output folder of :mod:`sclerp_qp.apps.output` (CSVs, figures, timed CSVs, renders), with
``summary.json`` last. Between the two a command may measure the plans (the door's
hand-to-handle gap) and pass what it found to the summary.

The folder is checked before any planning (:func:`~sclerp_qp.apps.folder.prepare_out_dir`),
and what an earlier run left is read (:func:`~sclerp_qp.apps.folder.read_previous`) before the
first file is written.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from ..planning.planner import plan_sequence
from ..planning.result import PlanResult
from .folder import read_previous
from .output import (
    MoveSummary,
    write_figures,
    write_paths,
    write_summary,
    write_timed,
)
from .render import RenderUnavailable
from .timed import TimedMove, check_samples, check_timing_options, time_moves, timing_summary

Results = Mapping[str, Sequence[PlanResult]]
"""For each method, one :class:`~sclerp_qp.PlanResult` per move."""

Timed = Mapping[str, Sequence[TimedMove]]
"""For each method, each move's part of its timed trajectory."""


class Stage(Protocol):
    """Runs a slow step inside the context it returns, e.g. showing its elapsed time.

    With ``bar`` the context may yield a callable taking the planner's
    :class:`~sclerp_qp.Progress`, which the planning then feeds (``plan(..., progress=...)``).
    """

    def __call__(self, message: str, bar: bool = False) -> AbstractContextManager[Any]: ...


def quiet(message: str, bar: bool = False) -> AbstractContextManager[None]:
    """A :class:`Stage` that shows nothing."""
    return nullcontext()


@dataclass(frozen=True)
class TimingOptions:
    """How the planned moves are timed (:func:`sclerp_qp.time_parameterize`) and sampled.

    Attributes:
        dt: Sampling step of the timed CSVs (s), positive.
        velocity_scale: Fraction of the joint velocity limits the trajectories use, in (0, 1].
        acceleration_scale: Fraction of the acceleration limits, in (0, 1].
        through: One trajectory through all moves (at rest between two only where the path
            turns back); else each move on its own, from rest to rest.

    Raises:
        InvalidInputError: A value outside its range (checked when made, before any planning).
    """

    dt: float = 0.01
    velocity_scale: float = 1.0
    acceleration_scale: float = 1.0
    through: bool = False

    def __post_init__(self) -> None:
        check_timing_options(self.dt, self.velocity_scale, self.acceleration_scale)

    def time(self, robot, plans: Sequence[PlanResult]) -> tuple[TimedMove, ...]:
        """The moves of one method, timed."""
        return time_moves(
            robot,
            plans,
            through=self.through,
            velocity_scale=self.velocity_scale,
            acceleration_scale=self.acceleration_scale,
        )

    def summary(self, timed: Timed) -> dict[str, object]:
        """The ``timing`` entry of ``summary.json``."""
        return timing_summary(
            timed, self.dt, self.velocity_scale, self.acceleration_scale, through=self.through
        )


class RenderStep(NamedTuple):
    """The MuJoCo renders of a command: the stage's message and what draws them.

    Attributes:
        message: Shown while the renders are made.
        draw: ``draw(results, timed, out_dir)`` writes the images and returns their paths;
            raises :class:`~sclerp_qp.apps.render.RenderUnavailable` where no OpenGL context
            can be made (the renders are then skipped with a note).
    """

    message: str
    draw: Callable[[Results, Timed, Path], Sequence[Path]]


@dataclass(frozen=True)
class Outputs:
    """What :func:`write_outputs` timed and wrote.

    Attributes:
        out_dir: The output folder.
        summaries: The table's rows (method x move), with the timed durations.
        timed: For each method, each move's timed trajectory.
        files: Every file written, ``summary.json`` last.
        render_note: Why there are no renders (empty when they were made or not asked for).
    """

    out_dir: Path
    summaries: tuple[MoveSummary, ...]
    timed: dict[str, tuple[TimedMove, ...]]
    files: tuple[Path, ...]
    render_note: str = ""


def plan_methods(
    robot,
    q_start: NDArray[np.float64],
    goals: Sequence[NDArray[np.float64]],
    methods: Sequence[str],
    message: Callable[[str], str],
    stage: Stage = quiet,
    **options: object,
) -> dict[str, tuple[PlanResult, ...]]:
    """Plan the goals in turn from ``q_start`` with each method (:func:`sclerp_qp.plan_sequence`).

    Args:
        robot: The robot.
        q_start: The start configuration.
        goals: The goal poses ``T_world_ee``, one a move.
        methods: ``"qp"`` and/or ``"pinv"``, in the order they run.
        message: The planning stage's message for a method.
        stage: Shows the planning (with a progress bar where it offers one).
        **options: Planner options (keywords of :func:`sclerp_qp.plan`).
    """
    results = {}
    for method in methods:
        with stage(message(method), bar=True) as report:
            bar = {"progress": report} if callable(report) else {}
            plans = plan_sequence(robot, q_start, goals, method=method, **options, **bar)
            results[method] = tuple(plans)
    return results


def write_outputs(
    out_dir: Path,
    robot,
    moves: Sequence[str],
    results: Results,
    timing: TimingOptions,
    *,
    title: str = "",
    obstacles: Sequence = (),
    stage: Stage = quiet,
    render: RenderStep | None = None,
    summary: Mapping[str, object] | None = None,
) -> Outputs:
    """Time the planned moves and write the output folder, ``summary.json`` last.

    Args:
        out_dir: A folder :func:`~sclerp_qp.apps.folder.prepare_out_dir` accepted.
        robot: The robot that was planned for.
        moves: The move names.
        results: For each method, one plan per move.
        timing: How the moves are timed and sampled.
        title: The figures' title.
        obstacles: Drawn in ``path.png``.
        stage: Shows each slow step.
        render: The MuJoCo renders, or None for none.
        summary: Further ``summary.json`` entries, in order, before ``timing`` and
            ``render_note``.
    """
    with stage("timing the moves with toppra"):
        timed = {method: timing.time(robot, plans) for method, plans in results.items()}
    check_samples(timed, timing.dt)  # before the folder is touched
    previous = read_previous(out_dir)
    with stage("writing CSVs and figures"):
        summaries = write_paths(out_dir, robot.names, moves, results)
        files = [out_dir / s.csv for s in summaries]
        files += write_figures(out_dir, robot, moves, results, title, obstacles=tuple(obstacles))
        summaries, timed_files = write_timed(
            out_dir, robot, moves, timed, summaries, timing.dt, title
        )
        files += timed_files
    note = ""
    if render is not None:
        try:
            with stage(render.message):
                files += render.draw(results, timed, out_dir)
        except RenderUnavailable as exc:
            note = f"renders skipped: {exc}"
    files.append(
        write_summary(
            out_dir,
            summaries,
            files,
            previous,
            **(summary or {}),
            **assumed_limits_entry(robot),
            timing=timing.summary(timed),
            render_note=note,
        )
    )
    return Outputs(out_dir, summaries, timed, tuple(files), note)


def assumed_limits_entry(robot) -> dict[str, dict[str, dict[str, float]]]:
    """The ``assumed_limits`` entry of ``summary.json`` when the robot's model gave some joints
    no speed (``velocity``) or acceleration limit: the default each took; else nothing."""
    assumed = getattr(robot, "assumed_limits", None)
    if not assumed or not (assumed.velocity or assumed.acceleration):
        return {}
    index = {name: i for i, name in enumerate(robot.names)}
    return {
        "assumed_limits": {
            "velocity": {j: float(robot.velocity_limits[index[j]]) for j in assumed.velocity},
            "acceleration": {
                j: float(robot.acceleration_limits[index[j]]) for j in assumed.acceleration
            },
        }
    }


def describe_goals(moves: Sequence[str], goals: Sequence[NDArray], decimals: int) -> dict:
    """The ``goals`` entry of ``summary.json``: each move's 4x4 goal, rounded."""
    return {m: np.round(T, decimals).tolist() for m, T in zip(moves, goals, strict=True)}
