"""Planned moves on timed trajectories: which part of which trajectory each move is."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from itertools import pairwise
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .._checks import check_positive
from ..errors import InvalidInputError
from ..planning.result import PlanResult
from ..timing import Trajectory, time_parameterize
from ..timing.parameterize import check_scale, limit_warning
from ..timing.trajectory import MAX_SAMPLES


class TimedMove(NamedTuple):
    """One move on a timed trajectory: the part of ``trajectory`` from ``start`` to ``end`` (s).

    Moves timed one by one each have their own trajectory (``start = 0``); moves timed through
    share one. ``warning`` is the move's own (its rows outside the joint limits), else "".
    """

    trajectory: Trajectory
    start: float
    end: float
    warning: str = ""

    @property
    def duration(self) -> float:
        """The move's duration (s)."""
        return self.end - self.start

    def sample(self, dt: float) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """``(t, q, qd, qdd)`` every ``dt`` from ``start`` to ``end`` (both included)."""
        t, *_ = self.trajectory.sample(dt)
        inside = t[(t > self.start + 1e-9 * dt) & (t < self.end - 1e-9 * dt)]
        t = np.concatenate([[self.start], inside, [self.end]]) if self.end > self.start else t[:1]
        return (t, *self.trajectory.at(t))


def time_moves(
    robot,
    plans: Sequence[PlanResult],
    *,
    through: bool = False,
    velocity_scale: float = 1.0,
    acceleration_scale: float = 1.0,
) -> tuple[TimedMove, ...]:
    """Time a sequence of moves with :func:`sclerp_qp.time_parameterize`.

    Args:
        robot: The robot.
        plans: One plan per move, each starting where the last ended.
        through: One trajectory through all moves (at rest between two only where the path
            turns back); else each move on its own, from rest to rest.
        velocity_scale: Fraction of the velocity limits, in (0, 1].
        acceleration_scale: Fraction of the acceleration limits, in (0, 1].
    """
    scales = {"velocity_scale": velocity_scale, "acceleration_scale": acceleration_scale}
    if not through:
        moves = []
        for p in plans:
            traj = time_parameterize(robot, p, **scales)
            moves.append(TimedMove(traj, 0.0, traj.duration, traj.warning))
        return tuple(moves)
    traj = time_parameterize(robot, list(plans), **scales)
    ends = np.cumsum([0] + [p.rows - 1 for p in plans])
    times = traj.t[ends]
    times[-1] = traj.duration
    return tuple(
        TimedMove(traj, float(a), float(b), limit_warning(robot, p.q))
        for (a, b), p in zip(pairwise(times), plans, strict=True)
    )


def _clock(timed: Sequence[TimedMove]) -> tuple[NDArray, NDArray, float]:
    """Each move's start on one clock, the shift from its trajectory's time, and the end."""
    starts, shifts = [], []
    previous, shift, end = None, 0.0, 0.0
    for part in timed:
        if part.trajectory is not previous:
            shift = end - part.start
        starts.append(part.start + shift)
        shifts.append(shift)
        previous, end = part.trajectory, part.end + shift
    return np.array(starts), np.array(shifts), end


def timeline(
    timed: Sequence[TimedMove], dt: float
) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray, NDArray]:
    """The moves one after the other on one clock, sampled every ``dt``.

    Moves on one shared trajectory keep its times; a move on its own trajectory starts when the
    one before it ends.

    Returns:
        ``(t, q, qd, qdd, move, starts)``: the times 0, dt, ..., end (the end included), the
        motion there, the index of the move each time falls in (the later one at a boundary),
        and each move's start time.
    """
    starts, shifts, end = _clock(timed)
    t = np.arange(int(np.floor(end / dt + 1e-9)) + 1) * dt
    if end - t[-1] > 1e-9 * dt:
        t = np.append(t, end)
    move = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(timed) - 1)
    n = len(timed[0].trajectory.names)
    q, qd, qdd = (np.empty((len(t), n)) for _ in range(3))
    for k, part in enumerate(timed):
        mine = move == k
        if mine.any():
            q[mine], qd[mine], qdd[mine] = part.trajectory.at(t[mine] - shifts[k])
    return t, q, qd, qdd, move, starts


MIN_DT = 1e-4
"""The smallest sampling step (s) of the timed CSVs: a row every 0.1 ms, finer than any arm's
controller needs; smaller steps only make files of millions of rows."""


def check_timing_options(dt: float, velocity_scale: float, acceleration_scale: float) -> None:
    """Refuse a sampling step below :data:`MIN_DT` and scales outside (0, 1], before planning.

    Raises:
        InvalidInputError: Naming the option and its valid range.
    """
    step = check_positive(dt, "dt (--dt)", " of seconds")
    if step < MIN_DT:
        raise InvalidInputError(
            f"dt (--dt) must be at least {MIN_DT:g} s (MIN_DT: a timed row every 0.1 ms), "
            f"got {step:g}"
        )
    for name, value in (("velocity", velocity_scale), ("acceleration", acceleration_scale)):
        check_scale(value, f"{name}_scale (--{name}-scale)", name)


def check_samples(timed: Mapping[str, Sequence[TimedMove]], dt: float) -> None:
    """Refuse a ``dt`` that would sample a trajectory more than
    :data:`~sclerp_qp.timing.trajectory.MAX_SAMPLES` times (a slow trajectory, e.g. at a
    small ``--velocity-scale``), before any file is written.

    Raises:
        InvalidInputError: Naming the method, the duration and the smallest ``dt`` allowed.
    """
    for method, moves in timed.items():
        for traj in {id(m.trajectory): m.trajectory for m in moves}.values():
            if traj.duration / dt + 2.0 > MAX_SAMPLES:
                raise InvalidInputError(
                    f"dt (--dt) = {dt:g} s would sample {method}'s {traj.duration:.4g} s "
                    f"trajectory {traj.duration / dt:.3g} times; at most {MAX_SAMPLES}: "
                    f"--dt >= {traj.duration / (MAX_SAMPLES - 2):.3g} s"
                )


def timing_summary(
    timed: Mapping[str, Sequence[TimedMove]],
    dt: float,
    velocity_scale: float,
    acceleration_scale: float,
    through: bool,
) -> dict[str, object]:
    """The ``timing`` entry of ``summary.json``: the options, each method's total duration and
    its trajectory's bound and warning."""
    methods = {}
    for method, parts in timed.items():
        starts, _, end = _clock(parts)
        trajectories = list(dict.fromkeys(p.trajectory for p in parts))
        methods[method] = {
            "duration_s": end,
            "lower_bound_s": sum(t.lower_bound for t in trajectories),
            "move_starts_s": starts.tolist(),
            "warnings": [t.warning for t in trajectories if t.warning],
        }
    return {
        "library": "toppra",
        "dt_s": dt,
        "velocity_scale": velocity_scale,
        "acceleration_scale": acceleration_scale,
        "through_moves": through,
        "methods": methods,
    }
