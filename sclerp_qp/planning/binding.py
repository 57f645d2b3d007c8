"""What stops a plan among obstacles: the clearance pair that binds where the rows end.

A blocked or stuck ``qp`` plan ends at a row from which the screw cannot go on. The pair to name
is the one whose clearance row (``n^T (J_a - J_b) dq <= k (d - clearance - margin)``, see
:mod:`sclerp_qp.ik.collision`) the wanted motion runs into: :func:`wanted_step` is the joint
displacement toward the next pose of the screw inside the joint limits, clearance ignored, and
:meth:`~sclerp_qp.ik.collision.ObstacleAvoidance.binding` takes the pair at (or within) the kept
distance that this step brings closer. Self pairs count like obstacles: the rows keep both.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..geometry.screw import ScrewMotion
from ..geometry.se3 import ORIENTATION_WEIGHT, point_jacobian, pose_error
from ..geometry.so3 import rotation_angle
from ..ik.collision import GeomDistance, ObstacleAvoidance
from ..ik.solvers import solve_box_qp
from ..robot.kinematic import Kinematic

LOOK_AHEAD = 0.02
"""How far along the screw (in tau) the wanted step aims beyond the row's nearest point."""

PRESSED = 1e-6
"""A joint within this fraction of its range from a limit is on it."""

_SAMPLES = 101
_DAMPING = 1e-6


def wanted_step(
    robot: Kinematic, q: NDArray, motion: ScrewMotion, within_limits: bool = True
) -> NDArray:
    """The joint displacement (n,) from ``q`` toward ``T(tau + LOOK_AHEAD)``, ``tau`` the screw
    point nearest ``T_world_ee(q)`` (position + 0.1 m/rad orientation): damped least squares on
    the world-frame pose error, inside the joint limits unless ``within_limits`` is False,
    clearance rows left out."""
    T, J_s = robot.kinematics(q)
    path = motion.at(np.linspace(0.0, 1.0, _SAMPLES))
    d = np.linalg.norm(path[:, :3, 3] - T[:3, 3], axis=1)
    d += ORIENTATION_WEIGHT * rotation_angle(np.swapaxes(path[:, :3, :3], -1, -2) @ T[:3, :3])
    tau = min(1.0, float(np.argmin(d)) / (_SAMPLES - 1) + LOOK_AHEAD)
    J = point_jacobian(T, J_s)
    e = pose_error(T, motion.at(tau))
    H = J.T @ J + _DAMPING * np.eye(robot.n)
    if not within_limits:
        return np.linalg.solve(H, J.T @ e)
    step = solve_box_qp(H, -J.T @ e, robot.lower - q, robot.upper - q)
    return np.zeros(robot.n) if step is None else step


def pressed_joints(robot: Kinematic, q: NDArray, motion: ScrewMotion) -> str:
    """The joints on a limit at ``q`` that the screw would take past it (the wanted step without
    limits), as a clause for a message, or "" if none."""
    step = wanted_step(robot, q, motion, within_limits=False)
    pressed = []
    for j in range(robot.n):
        tight = PRESSED * (robot.upper[j] - robot.lower[j])
        if q[j] <= robot.lower[j] + tight and step[j] < 0.0:
            pressed.append(f"{robot.names[j]!r} on its lower limit {robot.lower[j]:.4g}")
        elif q[j] >= robot.upper[j] - tight and step[j] > 0.0:
            pressed.append(f"{robot.names[j]!r} on its upper limit {robot.upper[j]:.4g}")
    if not pressed:
        return ""
    if len(pressed) == 1:
        return f"joint {pressed[0]}, which the screw would take past it"
    return f"joints {'; '.join(pressed)}, which the screw would take past them"


def binding_pair(
    avoid: ObstacleAvoidance, robot: Kinematic, q: NDArray, motion: ScrewMotion
) -> GeomDistance | None:
    """The clearance pair that binds at ``q`` for the screw ``motion``, or None (see the module)."""
    return avoid.binding(q, wanted_step(robot, q, motion))
