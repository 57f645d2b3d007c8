"""Where the screw leaves the poses reachable inside the limits: the forced part of a deviation.

A repaired path that leaves the screw may do so because it must: some poses ``T(tau)`` of the
screw are reached by no configuration inside the limits. :func:`screw_reach` samples the screw on
a tau grid and runs a multi-start IK inside the limits on each pose, seeded by continuation from
the previous tau, by the path's row nearest that pose and by three random configurations, then
24 more random starts where those fail. The path's rows are configurations inside the limits
too: a pose one of them reaches counts as reached, and none is called farther from reach than
the nearest row. A pose that no start reaches within the tolerances is
outside the reach found; its distance is that of the closest pose found, position + 0.1 m/rad
orientation. The estimate is one-sided: "unreachable" means not found.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..geometry.screw import ScrewMotion
from ..geometry.so3 import rotation_angle
from ..ik.multistart import IkSolution, solve_from
from ..robot.kinematic import Kinematic

GRID = 21
"""Poses of the screw sampled, tau = 0, 0.05, ..., 1."""


class ForcedDeviation(NamedTuple):
    """The stretch of the screw that no configuration inside the limits was found to reach.

    Attributes:
        tau_range: The first and last sampled tau whose pose was not reached.
        distance: The largest distance from such a pose to the closest pose reached inside the
            limits (m-equivalent: position + 0.1 m/rad orientation).
        position: That pose's position distance (m).
        orientation: Its orientation distance (rad).
    """

    tau_range: tuple[float, float]
    distance: float
    position: float
    orientation: float

    def sentence(self) -> str:
        """The result message's account of it."""
        a, b = self.tau_range
        return (
            f"no configuration inside the limits was found reaching the screw for tau in "
            f"[{a:.2f}, {b:.2f}] (the closest pose found is up to {self.position * 1e3:.1f} mm and "
            f"{self.orientation:.3f} rad away): the limits likely force up to that much "
            "deviation there"
        )


def screw_reach(
    robot: Kinematic,
    motion: ScrewMotion,
    rows: NDArray,
    rng: np.random.Generator,
    position_tolerance: float,
    orientation_tolerance: float,
    solver: str = "daqp",
) -> ForcedDeviation | None:
    """The forced part of a path's deviation, or None if every sampled pose was reached.

    Args:
        robot: The robot.
        motion: The screw ``T(tau)`` from ``T_start`` to ``T_goal``.
        rows: The planned rows (N, n), seeds for the IK at each tau.
        rng: Random starts.
        position_tolerance: A pose is reached within this (m).
        orientation_tolerance: And this (rad).
        solver: The QP backend.
    """
    taus = np.linspace(0.0, 1.0, GRID)
    tol = (position_tolerance, orientation_tolerance)
    poses = np.array([robot.kinematics(q)[0] for q in rows])
    previous = rows[0]
    missed: list[tuple[float, IkSolution]] = []
    for tau in taus:
        T_tau = motion.at(tau)
        witness = _nearest_row(poses, rows, T_tau)  # the path's rows are in-limit witnesses
        if witness.reaches(*tol):
            previous = witness.q
            continue
        starts = [previous, witness.q, *(rng.uniform(robot.lower, robot.upper) for _ in range(3))]
        solutions: list[IkSolution] = []
        attempts = [witness, *solve_from(robot, T_tau, starts, tol, solver, 1, solutions)]
        if not solutions:
            nearest = min(attempts, key=lambda a: a.error).q
            more = [nearest, *(rng.uniform(robot.lower, robot.upper) for _ in range(24))]
            attempts += solve_from(robot, T_tau, more, tol, solver, 1, solutions)
        closest = min(attempts, key=lambda a: a.error)
        if solutions:
            previous = solutions[0].q
        else:
            missed.append((float(tau), closest))
            previous = closest.q
    if not missed:
        return None
    worst = max((m[1] for m in missed), key=lambda a: a.error)
    return ForcedDeviation(
        (missed[0][0], missed[-1][0]), worst.error, worst.position_error, worst.orientation_error
    )


def _nearest_row(poses: NDArray, rows: NDArray, T: NDArray) -> IkSolution:
    """The row whose pose is nearest ``T`` (position + 0.1 m/rad orientation), as an attempt."""
    position = np.linalg.norm(poses[:, :3, 3] - T[:3, 3], axis=1)
    orientation = rotation_angle(np.swapaxes(poses[:, :3, :3], 1, 2) @ T[:3, :3])
    k = int(np.argmin(position + 0.1 * orientation))
    return IkSolution(rows[k].copy(), float(position[k]), float(orientation[k]))
