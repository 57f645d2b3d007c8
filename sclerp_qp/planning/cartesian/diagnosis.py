"""Why a waypoint of a path fails: a fresh look at it and the one before.

Given the first waypoint ``i`` that the search's best path does not reach, keep clear, or join
to waypoint ``i - 1`` within the waypoint step, :func:`diagnose` solves waypoints ``i - 1`` and
``i`` again from more random starts, each solution walked along its self-motion
(:func:`~.waypoint_ik.walked_solutions`), and says which holds:

- no configuration inside the limits reaches waypoint ``i``: ``UNREACHABLE`` (how many starts
  the verdict rests on);
- every one found comes within the clearance: ``COLLIDES`` (the least-colliding one's closest
  pair);
- else no move from waypoint ``i - 1`` to ``i`` within the step was found: ``RECONFIGURATION``,
  with the smallest move found between the clear configurations of the two waypoints (the
  path's own included), its largest joint move and joint.

Each verdict is what was *found*: "not found" from these starts, not a proof.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ...robot.kinematic import Kinematic
from ...robot.poe import PoeChain
from .clearance import BatchClearance
from .graph import step_ratios
from .result import FailureReason, PathFailure
from .search import Search, SearchSettings
from .waypoint_ik import walked_solutions

STARTS = 4
"""The diagnosis uses this many times the search's random starts a waypoint."""


def diagnose(
    robot: Kinematic,
    chain: PoeChain,
    poses: NDArray,
    found: Search,
    i: int,
    settings: SearchSettings,
    rng: np.random.Generator,
    clear: BatchClearance | None,
) -> PathFailure:
    """The failure of waypoint ``i`` of ``found`` (module docstring)."""
    lower, upper = np.asarray(robot.lower, float), np.asarray(robot.upper, float)
    n = len(lower)
    count = STARTS * settings.starts
    starts = rng.uniform(lower, upper, (2, count, n))
    before, here = walked_solutions(
        robot,
        chain,
        poses[[max(i - 1, 0), i]],
        starts,
        settings.tolerances,
        settings.spacing,
        settings.walk,
    )
    refined = found.refined
    if refined.reached[i]:
        here = np.vstack([here, found.q[i][None]])
    if len(here) == 0:
        return PathFailure(
            i,
            FailureReason.UNREACHABLE,
            f"no configuration inside the limits was found that reaches waypoint {i} "
            f"(the batched IK from {count} random starts, each solution walked along its "
            "self-motion)",
        )
    free = here
    if clear is not None:
        d = _smallest(clear, here)
        free = here[d >= settings.clearance]
        if len(free) == 0:
            best = here[int(np.argmax(d))]
            pair, distance = _closest_pair(clear, best)
            return PathFailure(
                i,
                FailureReason.COLLIDES,
                f"every one of the {len(here)} configurations found that reach waypoint {i} "
                f"comes within the clearance {settings.clearance * 1e3:.1f} mm; the least "
                f"colliding has {pair[0]!r} and {pair[1]!r} {distance * 1e3:.1f} mm apart",
            )
    if i == 0:
        return PathFailure(
            0,
            FailureReason.RECONFIGURATION,
            "clear configurations of waypoint 0 exist, but no path from them through the next "
            "waypoints within max_waypoint_step was found",
        )
    previous = np.vstack([before, found.q[i - 1][None]])
    if clear is not None:
        previous = previous[_smallest(clear, previous) >= settings.clearance]
    if len(previous) == 0:
        previous = found.q[i - 1][None]
    ratio = step_ratios(previous, free, settings.step)
    a, b = np.unravel_index(int(np.argmin(ratio)), ratio.shape)
    move = np.abs(free[b] - previous[a])
    j = int(np.argmax(move / settings.step))
    size = float(move[j])
    unit = "rad" if robot.joint_types[j] == "revolute" else "m"
    shown = f"{math.degrees(size):.1f} deg" if unit == "rad" else f"{size * 1e3:.1f} mm"
    if ratio[a, b] <= 1.0:
        text = (
            f"a move from waypoint {i - 1} to {i} within max_waypoint_step exists between "
            "configurations found there, but no path through the earlier waypoints reaching it "
            "was found" + _best_path(found, i, settings, clear)
        )
    else:
        text = (
            f"no move from waypoint {i - 1} to {i} within max_waypoint_step was found; the "
            f"smallest found moves joint {robot.names[j]!r} by {shown} "
            f"({ratio[a, b]:.2g} times its bound)"
        )
    return PathFailure(i, FailureReason.RECONFIGURATION, text, size, robot.names[j])


def _best_path(found: Search, i: int, settings: SearchSettings, clear) -> str:
    """What the best path found does at waypoint ``i``: its closest pair there when within the
    clearance, its largest joint move there when beyond the step."""
    notes = []
    if clear is not None and found.refined.clearance[i] < settings.clearance:
        pair, distance = _closest_pair(clear, found.q[i])
        notes.append(
            f"{pair[0]!r} and {pair[1]!r} {distance * 1e3:.1f} mm apart, within the "
            f"{settings.clearance * 1e3:.1f} mm the search keeps"
        )
    if i > 0 and found.refined.steps[i - 1] > 1.0:
        notes.append(f"a joint moves {found.refined.steps[i - 1]:.2g} times its bound")
    return f" (the best path found has {' and '.join(notes)} there)" if notes else ""


def _smallest(clear: BatchClearance, Q: NDArray) -> NDArray:
    c = clear.clearances(Q)
    return np.minimum(c.obstacle, c.self)


def _closest_pair(clear: BatchClearance, q: NDArray) -> tuple[tuple[str, str], float]:
    d = clear.distances(q[None])[0]
    k = int(np.argmin(d))
    return (clear.obstacle_names + clear.self_names)[k], float(d[k])
