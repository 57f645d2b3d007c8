"""Inverse kinematics inside the joint limits: the goal configurations the repair steers toward.

Each solve iterates the differential-IK QP of :mod:`sclerp_qp.ik.qp` on the full pose error, with
the joint limits as hard bounds, from several starting configurations (multi-start).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..geometry.se3 import point_jacobian, pose_error
from ..robot.kinematic import Kinematic
from .qp import QpWeights, qp_step


@dataclass(frozen=True)
class IkSolution:
    """One IK solve: the configuration and its remaining pose error.

    Attributes:
        q: The configuration found (inside the limits unless solved without them).
        position_error: |p(q) - p_goal| (m).
        orientation_error: The angle between R(q) and R_goal (rad).
    """

    q: NDArray
    position_error: float
    orientation_error: float

    def reaches(self, position_tolerance: float, orientation_tolerance: float) -> bool:
        """True if both errors are within the tolerances."""
        return (
            self.position_error <= position_tolerance
            and self.orientation_error <= orientation_tolerance
        )


_STALL = 10
_IK_WEIGHTS = QpWeights(position=1.0, orientation=0.5, damping=1e-5, posture=0.0)


def solve_ik(
    robot: Kinematic,
    T_goal: NDArray,
    q_init: NDArray,
    position_tolerance: float = 1e-5,
    orientation_tolerance: float = 1e-4,
    max_iterations: int = 100,
    within_limits: bool = True,
    solver: str = "daqp",
) -> IkSolution:
    """Iterate the QP from ``q_init`` until ``T_world_ee(q)`` reaches ``T_goal`` or progress stops.

    Each iteration moves at most 0.5 rad (or m) a joint and at most 0.2 m / 0.5 rad of pose error,
    which keeps the linearisation honest far from the goal.

    Args:
        robot: The robot.
        T_goal: The goal pose ``T_world_ee``.
        q_init: The starting configuration.
        position_tolerance: Stop below this position error (m).
        orientation_tolerance: Stop below this orientation error (rad).
        max_iterations: The iteration budget.
        within_limits: Keep every iterate inside ``[lower, upper]``; False solves without limits
            (to tell a goal beyond reach from one that only the limits forbid).
        solver: The QP backend.

    Returns:
        The last iterate and its errors.
    """
    lower = robot.lower if within_limits else np.full(robot.n, -np.inf)
    upper = robot.upper if within_limits else np.full(robot.n, np.inf)
    q = np.clip(q_init, lower, upper)
    best, best_error, stalled = None, np.inf, 0
    for _ in range(max_iterations):
        T, J_s = robot.kinematics(q)
        e = pose_error(T, T_goal)
        ep, ew = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
        error = ep + 0.1 * ew
        stalled = 0 if error < 0.99 * best_error else stalled + 1
        if best is None or error < best_error:  # an overflowing error (inf) is still an iterate
            best, best_error = IkSolution(q.copy(), ep, ew), error
        if ep <= position_tolerance and ew <= orientation_tolerance:
            break
        if stalled >= _STALL:  # pinned against the limits: this start will not get there
            break
        e[:3] *= min(1.0, 0.2 / max(ep, 1e-12))
        e[3:] *= min(1.0, 0.5 / max(ew, 1e-12))
        lb = np.maximum(lower - q, -0.5)
        ub = np.minimum(upper - q, 0.5)
        dq = qp_step(point_jacobian(T, J_s), e, lb, ub, _IK_WEIGHTS, solver=solver)
        if dq is None or np.abs(dq).max() < 1e-12:
            break
        q = np.clip(q + dq, lower, upper)
    assert best is not None
    return best


def goal_configurations(
    robot: Kinematic,
    T_goal: NDArray,
    seeds: list[NDArray],
    samples: int,
    rng: np.random.Generator,
    position_tolerance: float,
    orientation_tolerance: float,
    solver: str = "daqp",
    enough: int = 4,
) -> tuple[list[IkSolution], IkSolution]:
    """Multi-start IK inside the limits: every distinct solution found, and the closest attempt.

    Args:
        robot: The robot.
        T_goal: The goal pose.
        seeds: Starting configurations tried first (e.g. the current and the start configuration).
        samples: How many further starts to draw uniformly inside the limits.
        rng: The random generator for those draws.
        position_tolerance: A solution reaches the goal within this (m).
        orientation_tolerance: And within this (rad).
        solver: The QP backend.
        enough: Stop once this many distinct solutions are found.

    Returns:
        ``(solutions, closest)``: the solutions that reach the goal, duplicates (within 1e-3 rad)
        removed, in the order found; and the attempt with the smallest error (a solution if any).
    """
    starts = list(seeds) + [rng.uniform(robot.lower, robot.upper) for _ in range(samples)]
    solutions: list[IkSolution] = []
    closest: IkSolution | None = None
    for q0 in starts:
        sol = solve_ik(
            robot, T_goal, q0, 0.1 * position_tolerance, 0.1 * orientation_tolerance, solver=solver
        )
        if closest is None or sol.position_error < closest.position_error:
            closest = sol
        if sol.reaches(position_tolerance, orientation_tolerance) and not any(
            np.abs(sol.q - s.q).max() < 1e-3 for s in solutions
        ):
            solutions.append(sol)
            if len(solutions) >= enough:
                break
    assert closest is not None
    return solutions, closest
