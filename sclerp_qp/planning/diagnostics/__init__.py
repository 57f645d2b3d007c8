"""What a repaired path's deviation rests on: the forced part, and where the screw's branch exits.

Where the kept path leaves the screw, two figures say how much of that the limits force:

- :mod:`.reach`: the stretch of the screw whose poses no configuration inside the limits was
  found to reach (:class:`ForcedDeviation`, ``PlanResult.screw_leaves_reach``);
- :mod:`.branch_exit`: for an arm without redundancy, where the only path that follows the screw
  from ``q_start`` leaves the limits (:class:`BranchExit`, ``PlanResult.screw_branch_exit``).

:func:`diagnose` computes both.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...geometry.screw import ScrewMotion
from ...ik.pose_loop import Tolerance
from ...robot.robot import Robot
from .branch_exit import BranchExit, screw_branch_exit
from .reach import ForcedDeviation, screw_reach


class Diagnosis(NamedTuple):
    """The two figures of a path that leaves the screw (each None where nothing was shown).

    Attributes:
        forced: The stretch of the screw outside the reach found inside the limits.
        branch_exit: Where the screw's only branch from ``q_start`` leaves the limits.
    """

    forced: ForcedDeviation | None
    branch_exit: BranchExit | None


def diagnose(
    robot: Robot,
    motion: ScrewMotion,
    rows: NDArray,
    q_start: NDArray,
    lower: NDArray,
    upper: NDArray,
    rng: np.random.Generator,
    tolerances: tuple[float, float],
    solver: str = "daqp",
) -> Diagnosis:
    """Both figures of the path ``rows`` (N, n) along ``motion`` from ``q_start``.

    Args:
        robot: The robot.
        motion: The screw ``T(tau)`` from ``T_world_ee(q_start)`` to the goal.
        rows: The kept path's rows, seeds of the reach search.
        q_start: The start configuration.
        lower: The joint limits the branch must keep (n,).
        upper: (n,).
        rng: Random starts of the reach search.
        tolerances: ``(position, orientation)``: a pose is reached within these (m, rad).
        solver: The QP backend of the sequential reach search.
    """
    forced = screw_reach(robot, motion, rows, rng, *tolerances, solver)
    exit_ = screw_branch_exit(robot, motion, q_start, lower, upper, Tolerance(*tolerances))
    return Diagnosis(forced, exit_)


__all__ = [
    "BranchExit",
    "Diagnosis",
    "ForcedDeviation",
    "diagnose",
    "screw_branch_exit",
    "screw_reach",
]
