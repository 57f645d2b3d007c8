"""What a result says about a repaired path's deviation: forced by the limits, or a detour.

Where a repaired path leaves the screw, two figures stand beside its own deviation ``(p, r)``
(the largest position and orientation distance of a row from the screw, by FK):

- the *forced* deviation ``(p_f, r_f)``: at the poses of the screw no configuration inside the
  limits was found to reach, how far the closest pose found is
  (:class:`~sclerp_qp.planning.diagnostics.ForcedDeviation`); and, among obstacles, at the
  poses that take the end-effector site within ``clearance - offset`` of an obstacle (``offset``
  the site's signed distance to its own body's geoms, negative inside them,
  :meth:`~sclerp_qp.ik.collision.ObstacleAvoidance.hand_offset`), how far the site must stay from
  them (:class:`ObstacleForced`; the distance to an obstacle changes by at most the distance
  moved). ``p_f`` is the larger of the two. It is a bound on *poses*: a path passing those poses
  must leave the screw by about that much there. It is not a bound on paths, which must also join
  the poses inside the limits; where every sampled pose was reached it is zero.
- the *detour ratio* ``max(p / max(p_f, P0), r / max(r_f, R0))`` with the floors
  ``(P0, R0)`` = :data:`DETOUR_FLOOR`: above :data:`DETOUR_RATIO` the path leaves the screw by
  more than twice what the limits are shown to force, and by more than 10 mm or 0.1 rad — a
  detour this planner took, not one shown to be forced.

Where the screw's only branch from ``q_start`` leaves the limits
(:class:`~sclerp_qp.planning.diagnostics.BranchExit`), every path must leave the screw, by an
amount not shown: no ratio is given then.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..geometry.screw import ScrewMotion
from ..ik.collision import ObstacleAvoidance
from .diagnostics import BranchExit, ForcedDeviation
from .diagnostics.reach import GRID

DETOUR_FLOOR = (0.005, 0.05)
"""The least forced deviation (m, rad) a detour ratio divides by: a path within twice it, 10 mm
and 0.1 rad, is never called a detour."""

DETOUR_RATIO = 2.0
"""A repaired path whose detour ratio exceeds this is reported as a detour."""

_TOLERANCE = (1e-4, 1e-3)
"""A path within the forced figures plus this (m, rad) is within them."""


class ObstacleForced(NamedTuple):
    """The poses of the screw that take the end-effector site too near an obstacle.

    Attributes:
        tau_range: The first and last sampled tau whose pose is too near.
        position: How far (m) the site must stay from the worst of those poses.
        obstacle: The obstacle there.
    """

    tau_range: tuple[float, float]
    position: float
    obstacle: str


def obstacle_forced(avoid: ObstacleAvoidance, motion: ScrewMotion) -> ObstacleForced | None:
    """Where obstacles keep the hand off the screw's poses (see the module), or None."""
    offset = avoid.hand_offset()
    if offset is None:
        return None
    taus = np.linspace(0.0, 1.0, GRID)
    needs = []
    for T in motion.at(taus):
        near = avoid.nearest_obstacle(T[:3, 3])
        needs.append((avoid.clearance - offset - near.distance, near.obstacle))
    short = [i for i, (need, _) in enumerate(needs) if need > 0.0]
    if not short:
        return None
    worst = max(short, key=lambda i: needs[i][0])
    span = (float(taus[short[0]]), float(taus[short[-1]]))
    return ObstacleForced(span, needs[worst][0], needs[worst][1])


class DeviationReport(NamedTuple):
    """A repaired path's deviation beside what the limits force.

    Attributes:
        detour_ratio: See the module; None where a branch exit forces an amount not shown.
        sentences: What the result's message says about it (may be empty).
    """

    detour_ratio: float | None
    sentences: tuple[str, ...]


def deviation_report(
    position: float,
    orientation: float,
    forced: ForcedDeviation | None,
    branch_exit: BranchExit | None,
    obstacles: ObstacleForced | None = None,
) -> DeviationReport:
    """The report on a repaired path that leaves the screw by ``(position, orientation)``.

    Args:
        position: The path's largest position deviation from the screw (m).
        orientation: Its largest orientation deviation (rad).
        forced: The poses no configuration inside the limits was found to reach, or None.
        branch_exit: Where the screw's only branch leaves the limits, or None.
        obstacles: The poses obstacles keep the hand off, or None.
    """
    sentences = []
    p_f, r_f = 0.0, 0.0
    if forced is not None:
        p_f, r_f = forced.position, forced.orientation
        a, b = forced.tau_range
        sentences.append(
            f"for tau in [{a:.2f}, {b:.2f}] no configuration inside the limits was found reaching "
            f"the screw: at the worst of those poses the closest pose found is {p_f * 1e3:.2f} mm "
            f"and {r_f:.3f} rad away, which the limits force there (a bound on poses, not on "
            "paths)"
        )
    if obstacles is not None:
        a, b = obstacles.tau_range
        keep = obstacles.position * 1e3
        sentences.append(
            f"for tau in [{a:.2f}, {b:.2f}] the screw takes the hand within the clearance of "
            f"obstacle {obstacles.obstacle!r}: its geoms keep the clearance only {keep:.2f} mm "
            "or more off the worst of those poses (a bound on poses, not on paths)"
        )
        p_f = max(p_f, obstacles.position)
    path = f"this path leaves the screw by {position * 1e3:.2f} mm and {orientation:.3f} rad"
    shown = forced is not None or obstacles is not None
    beyond = position > p_f + _TOLERANCE[0] or orientation > r_f + _TOLERANCE[1]
    if shown and beyond:
        what = "limits" if obstacles is None else "limits and obstacles"
        sentences.append(
            f"{path}, more than that: the {what} are shown to force the {p_f * 1e3:.2f} mm and "
            f"{r_f:.3f} rad, not the rest"
        )
    if branch_exit is not None:
        sentences.append(branch_exit.sentence())
        return DeviationReport(None, tuple(sentences))
    ratio = max(position / max(p_f, DETOUR_FLOOR[0]), orientation / max(r_f, DETOUR_FLOOR[1]))
    if ratio > DETOUR_RATIO:
        detail = f"{ratio:.1f} times the forced deviation"
        if not shown:
            detail = f"{path}; every sampled pose of the screw was reached inside the limits"
        sentences.append(
            f"a detour ({detail}): a path nearer the screw may exist, and none of this detour is "
            "shown to be forced"
        )
    return DeviationReport(ratio, tuple(sentences))
