"""Inverse kinematics inside the joint limits: the goal configurations the repair steers toward.

Each solve iterates the row QP of :class:`~sclerp_qp.ik.row_qp.RowQP` (mink's FrameTask toward
the goal, DampingTask, the joint limits as hard bounds) from several starting configurations
(multi-start).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..geometry.se3 import ORIENTATION_WEIGHT
from ..robot.kinematic import Kinematic
from ..robot.poe import poe_chain
from .batch_ik import batch_ik
from .pose_loop import RowBox, Stall, Tolerance, drive
from .row_qp import RowQP
from .weights import QpWeights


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

    @property
    def error(self) -> float:
        """The remaining error as one figure, position + 0.1 m/rad orientation (m)."""
        return self.position_error + ORIENTATION_WEIGHT * self.orientation_error

    def reaches(self, position_tolerance: float, orientation_tolerance: float) -> bool:
        """True if both errors are within the tolerances."""
        return (
            self.position_error <= position_tolerance
            and self.orientation_error <= orientation_tolerance
        )


_STALL = 10
_IK_WEIGHTS = QpWeights(position=1.0, orientation=0.5, damping=1e-5, posture=0.0)
_MAX_MOVE = 0.5  # the most a joint moves in one IK iteration (rad or m)


def pose_ik(
    robot: Kinematic,
    T_goal: NDArray,
    q_init: NDArray,
    position_tolerance: float = 1e-5,
    orientation_tolerance: float = 1e-4,
    max_iterations: int = 100,
    within_limits: bool = True,
    solver: str = "daqp",
    patience: int = _STALL,
    row_qp: RowQP | None = None,
) -> IkSolution:
    """Iterate the row QP from ``q_init`` until ``T_world_ee(q)`` reaches ``T_goal`` or stalls.

    :func:`~sclerp_qp.ik.pose_loop.drive`: each iteration moves at most 0.5 rad (or m) a joint
    and targets a pose at most 0.2 m and 0.5 rad from the current one toward ``T_goal``, which
    keeps the linearisation honest far from the goal.

    Args:
        robot: The robot.
        T_goal: The goal pose ``T_world_ee``.
        q_init: The starting configuration.
        position_tolerance: Stop below this position error (m).
        orientation_tolerance: Stop below this orientation error (rad).
        max_iterations: The most row QP solves.
        within_limits: Keep every iterate inside ``[lower, upper]``; False solves without limits
            (to tell a goal beyond reach from one that only the limits forbid).
        solver: The QP backend.
        patience: Give up after this many iterations without a 1% improvement (a start pinned
            against the limits).
        row_qp: The row QP to iterate (built from ``robot``, ``solver`` and IK weights if None).

    Returns:
        The best iterate and its errors (position and rotation angle, world frame).
    """
    row = RowQP(robot, _IK_WEIGHTS, solver) if row_qp is None else row_qp  # type: ignore[arg-type]
    lower = robot.lower if within_limits else np.full(robot.n, -np.inf)
    upper = robot.upper if within_limits else np.full(robot.n, np.inf)
    got = drive(
        row,
        robot.kinematics,
        np.clip(q_init, lower, upper),
        T_goal,
        Tolerance(position_tolerance, orientation_tolerance),
        lambda q: RowBox.around(q, lower, upper, _MAX_MOVE),
        max_iterations,
        stall=Stall(0.99, patience),
        far=True,
        keep_best=True,
    )
    return IkSolution(got.q.copy(), got.position_error, got.orientation_error)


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
    attempts = solve_from(
        robot,
        T_goal,
        starts,
        (position_tolerance, orientation_tolerance),
        solver,
        enough,
        solutions,
    )
    return solutions, min(attempts, key=lambda s: s.position_error)


def solve_from(
    robot: Kinematic,
    T_goal: NDArray,
    starts: Sequence[NDArray],
    tol: tuple[float, float],
    solver: str,
    enough: int,
    solutions: list[IkSolution],
    **ik: int,
) -> list[IkSolution]:
    """Solve from each start; add distinct solutions to ``solutions``; return every attempt.

    Stops once ``solutions`` holds ``enough``; ``ik`` goes to :func:`pose_ik`.
    """
    attempts = []
    row = RowQP(robot, _IK_WEIGHTS, solver)  # type: ignore[arg-type]
    for q0 in starts:
        sol = pose_ik(robot, T_goal, q0, *Tolerance(*tol).final, solver=solver, row_qp=row, **ik)
        attempts.append(sol)
        if _add_distinct(sol, solutions, tol) and len(solutions) >= enough:
            break
    return attempts


def _add_distinct(sol: IkSolution, solutions: list[IkSolution], tol: tuple[float, float]) -> bool:
    """Append ``sol`` to ``solutions`` if it reaches the goal within ``tol`` and differs from each
    of them by 1e-3 or more on some joint; whether it was appended."""
    if sol.reaches(*tol) and not any(np.abs(sol.q - s.q).max() < 1e-3 for s in solutions):
        solutions.append(sol)
        return True
    return False


def _closest(attempts: Sequence[IkSolution], count: int) -> list[NDArray]:
    """The configurations of the ``count`` attempts of smallest error."""
    return [a.q for a in sorted(attempts, key=IkSolution.error.fget)[:count]]


def _solve_batched(
    robot: Kinematic,
    T_goal: NDArray,
    seeds: Sequence[NDArray],
    rng: np.random.Generator,
    tol: tuple[float, float],
    solutions: list[IkSolution],
) -> list[IkSolution]:
    """The batched IK from ``seeds`` and :data:`BATCH_DRAWS` random starts; like
    :func:`solve_from`, add up to four distinct solutions (the closest first) and return every
    attempt. Nothing for a robot without a PoE chain."""
    chain = poe_chain(robot)
    if chain is None:
        return []
    draws = rng.uniform(robot.lower, robot.upper, (BATCH_DRAWS, robot.n))
    starts = np.vstack([*seeds, draws])
    found = batch_ik(
        robot,
        chain,
        np.broadcast_to(T_goal, (len(starts), 4, 4)),
        starts,
        *Tolerance(*tol).final,
        max_iterations=BATCH_ITERATIONS,
        patience=20,
    )
    attempts = [
        IkSolution(q.copy(), float(p), float(o))
        for q, p, o in zip(found.q, found.position_error, found.orientation_error, strict=True)
    ]
    for sol in sorted(attempts, key=IkSolution.error.fget):
        if len(solutions) >= 4:
            break
        _add_distinct(sol, solutions, tol)
    return attempts


class GoalSearch(NamedTuple):
    """What the escalating goal IK found.

    Attributes:
        solutions: Distinct configurations inside the limits that reach the goal.
        closest: The attempt with the smallest error (a solution if any).
        starts: How many IK starts were tried (and polished), which is what "not found" rests on.
    """

    solutions: list[IkSolution]
    closest: IkSolution
    starts: int


ESCALATION = 8
"""The second stage draws this many times ``samples`` further random starts (at least 64)."""

BATCH_DRAWS, BATCH_ITERATIONS = 256, 200
"""Random starts and iteration budget of the fourth stage, the batched IK."""


def find_goal_configurations(
    robot: Kinematic,
    T_goal: NDArray,
    seeds: list[NDArray],
    samples: int,
    rng: np.random.Generator,
    position_tolerance: float,
    orientation_tolerance: float,
    solver: str = "daqp",
    extra_seeds: Sequence[NDArray] = (),
) -> GoalSearch:
    """Goal configurations inside the limits, escalating before it reports none.

    1. :func:`goal_configurations` from ``seeds`` and ``samples`` random starts.
    2. If none reaches the goal: the limit-free IK solution from the closest attempt, clipped into
       the limits, the ``extra_seeds`` (e.g. rows of the blocked path) and
       ``max(64, ESCALATION * samples)`` further random starts.
    3. If still none: the four closest attempts polished with 500 iterations and no stall test
       (Levenberg-Marquardt steps inside the box), which finishes goals pinned against limits.
    4. If still none and the robot has a product-of-exponentials chain: the batched IK
       (:func:`~sclerp_qp.ik.batch_ik.batch_ik`, errors rechecked by MuJoCo) from those four and
       :data:`BATCH_DRAWS` random starts at once (a Baxter goal with three joints on their
       limits, missed by the 116 starts before, is found from 64).

    A goal is called unreachable only after all of this, and :attr:`GoalSearch.starts` says how
    many starts that was.
    """
    tol = (position_tolerance, orientation_tolerance)
    solutions: list[IkSolution] = []
    stage1 = list(seeds) + [rng.uniform(robot.lower, robot.upper) for _ in range(samples)]
    attempts = solve_from(robot, T_goal, stage1, tol, solver, 4, solutions)
    if not solutions:
        nearest = min(attempts, key=IkSolution.error.fget)
        free = pose_ik(robot, T_goal, nearest.q, within_limits=False, solver=solver)
        draws = max(64, ESCALATION * samples)
        stage2 = [np.clip(free.q, robot.lower, robot.upper), *extra_seeds]
        stage2 += [rng.uniform(robot.lower, robot.upper) for _ in range(draws)]
        attempts += solve_from(robot, T_goal, stage2, tol, solver, 4, solutions)
    if not solutions:
        stage3 = _closest(attempts, 4)
        attempts += solve_from(
            robot, T_goal, stage3, tol, solver, 1, solutions, max_iterations=500, patience=500
        )
    if not solutions:
        attempts += _solve_batched(robot, T_goal, _closest(attempts, 4), rng, tol, solutions)
    closest = solutions[0] if solutions else min(attempts, key=IkSolution.error.fget)
    return GoalSearch(solutions, closest, len(attempts))
