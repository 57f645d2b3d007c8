"""Where the screw leaves the poses reachable inside the limits: the forced part of a deviation.

A repaired path that leaves the screw may do so because it must: some poses ``T(tau)`` of the
screw are reached by no configuration inside the limits. :func:`screw_reach` samples the screw on
a tau grid (:data:`GRID` poses) and runs a multi-start IK inside the limits on each pose. The
path's rows are configurations inside the limits too: a pose one of them reaches counts as
reached, and none is called farther from reach than the nearest row.

The other poses are solved together by the batched IK (:func:`~sclerp_qp.ik.batch_ik.batch_ik`
on the chain's product of exponentials), in rounds over every pose still missed, each round
stopping a pose's starts at its first solution:

1. from the row of the path nearest the pose (:data:`FIRST_ITERATIONS` iterations);
2. from the next :data:`NEAR_ROWS` - 1 nearest rows, the neighbouring taus' best configurations
   (their solutions: continuation from both sides), the pose's closest attempt and
   :data:`DRAWS` random configurations inside the limits (:data:`DRAW_ITERATIONS` iterations);
3. from the :data:`POLISHED` closest distinct attempts of each pose still missed and its
   neighbours' best again, each start both by least squares and minimising the distance itself
   (``closest=True``: reweighted least squares on position + 0.1 m/rad orientation), which also
   finishes starts cut short by the iteration budgets of rounds 1 and 2; repeated (at most
   :data:`POLISH_ROUNDS` times) on the missed poses beside one that came closer, so that the
   closest poses continue along the screw as in the sequential search.

Every reported error is MuJoCo's (the batched IK rechecks its results by ``robot.kinematics``).
A robot without a product-of-exponentials description
(:func:`~sclerp_qp.robot.poe.poe_chain` gives None) takes the sequential search instead: the row
QP IK (:func:`~sclerp_qp.ik.multistart.pose_ik`) tau after tau, seeded by continuation from the
previous tau, by the nearest row and by three random configurations, then 24 more random starts
where those fail.

A pose that no start reaches within the tolerances is outside the reach found; its distance is
that of the closest pose found, position + 0.1 m/rad orientation. The estimate is one-sided:
"unreachable" means not found.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...geometry.screw import ScrewMotion
from ...geometry.se3 import ORIENTATION_WEIGHT
from ...geometry.so3 import rotation_angle
from ...ik.batch_ik import batch_ik
from ...ik.multistart import IkSolution, solve_from
from ...ik.pose_loop import Tolerance
from ...robot.kinematic import Kinematic
from ...robot.poe import PoeChain, poe_chain

GRID = 21
"""Poses of the screw sampled, tau = 0, 0.05, ..., 1."""

NEAR_ROWS = 4
"""Rows of the path nearest a pose that start the batched search (the nearest in round 1, the
others in round 2)."""

FIRST_ITERATIONS = 30
"""Iteration budget of round 1 (from the nearest row only)."""

DRAWS = 27
"""Random starts of a pose still missed in round 2 (as many as the sequential search draws,
3 + 24)."""

DRAW_ITERATIONS = 60
"""Iteration budget of round 2."""

POLISHED = 3
"""Closest distinct attempts of a pose still missed that round 3 polishes."""

POLISH_ITERATIONS, POLISH_PATIENCE = 100, 10
"""Iteration budget and patience of round 3."""

POLISH_ROUNDS, POLISH_GAIN = 6, 1e-5
"""Round 3 runs again, at most this many times in all, on the missed poses beside one whose
closest attempt came closer by more than this (m): the closest poses continue along the screw,
as in the sequential search."""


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


class TauReach(NamedTuple):
    """What the search found at one sampled pose of the screw.

    Attributes:
        tau: The screw parameter.
        reached: True if a configuration inside the limits reaches ``T(tau)``.
        closest: That configuration, or the closest attempt.
    """

    tau: float
    reached: bool
    closest: IkSolution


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
        solver: The QP backend (of the sequential search).
    """
    found = reach_by_tau(
        robot, motion, rows, rng, position_tolerance, orientation_tolerance, solver
    )
    missed = [f for f in found if not f.reached]
    if not missed:
        return None
    worst = max((m.closest for m in missed), key=lambda a: a.error)
    return ForcedDeviation(
        (missed[0].tau, missed[-1].tau), worst.error, worst.position_error, worst.orientation_error
    )


def reach_by_tau(
    robot: Kinematic,
    motion: ScrewMotion,
    rows: NDArray,
    rng: np.random.Generator,
    position_tolerance: float,
    orientation_tolerance: float,
    solver: str = "daqp",
    batched: bool | None = None,
) -> list[TauReach]:
    """Per sampled tau, whether ``T(tau)`` was reached inside the limits and the closest attempt.

    Args:
        robot: The robot.
        motion: The screw.
        rows: The planned rows (N, n).
        rng: Random starts.
        position_tolerance: A pose is reached within this (m).
        orientation_tolerance: And this (rad).
        solver: The QP backend of the sequential search.
        batched: True forces the batched search (the robot must have a PoE chain), False the
            sequential one; None takes the batched one when the chain exists.
    """
    chain = poe_chain(robot) if batched is not False else None
    if batched and chain is None:
        raise ValueError("the robot has no product-of-exponentials chain for the batched search")
    tol = (position_tolerance, orientation_tolerance)
    rows = np.asarray(rows, dtype=float)
    taus = np.linspace(0.0, 1.0, GRID)
    if chain is None:
        return _sequential(robot, motion, taus, rows, rng, tol, solver)
    return _batched(robot, chain, motion, taus, rows, rng, tol)


def _sequential(
    robot: Kinematic,
    motion: ScrewMotion,
    taus: NDArray,
    rows: NDArray,
    rng: np.random.Generator,
    tol: tuple[float, float],
    solver: str,
) -> list[TauReach]:
    """The row-QP IK tau after tau (see the module docstring)."""
    poses = np.array([robot.kinematics(q)[0] for q in rows])
    previous = rows[0]
    found: list[TauReach] = []
    for tau in taus:
        T_tau = motion.at(tau)
        witness = _nearest_rows(poses, rows, T_tau, 1)[0]  # the path's rows are in-limit witnesses
        if witness.reaches(*tol):
            previous = witness.q
            found.append(TauReach(float(tau), True, witness))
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
            found.append(TauReach(float(tau), True, solutions[0]))
        else:
            previous = closest.q
            found.append(TauReach(float(tau), False, closest))
    return found


def _batched(
    robot: Kinematic,
    chain: PoeChain,
    motion: ScrewMotion,
    taus: NDArray,
    rows: NDArray,
    rng: np.random.Generator,
    tol: tuple[float, float],
) -> list[TauReach]:
    """The batched IK over every pose still missed, in rounds (see the module docstring)."""
    poses = chain.fk(rows)
    targets = motion.at(taus)
    best: list[IkSolution] = []
    reached = np.zeros(len(taus), dtype=bool)
    near: list[list[IkSolution]] = []
    for k, T_tau in enumerate(targets):
        near.append(_nearest_rows(poses, rows, T_tau, NEAR_ROWS))
        best.append(_exact(robot, near[k][0], T_tau))  # ranked by the PoE, judged by MuJoCo
        reached[k] = best[k].reaches(*tol)
    attempts: list[list[IkSolution]] = [[b] for b in best]  # of the poses not reached
    stop = Tolerance(*tol).final  # a reached pose is reached with margin

    def solve(jobs: list[tuple[int, NDArray]], **ik: object) -> set[int]:
        """Run the IK on (tau index, start) jobs, one solution per tau enough; keep each tau's
        attempts; return the taus newly reached."""
        if not jobs:
            return set()
        index = np.array([k for k, _ in jobs])
        starts = np.array([q for _, q in jobs])
        result = batch_ik(robot, chain, targets[index], starts, *stop, groups=index, **ik)
        hits = result.reaches(*tol)
        new: set[int] = set()
        for j, k in enumerate(index):
            if reached[k]:
                continue
            attempt = IkSolution(
                result.q[j], float(result.position_error[j]), float(result.orientation_error[j])
            )
            if hits[j]:
                best[k], reached[k] = attempt, True
                new.add(int(k))
                continue
            attempts[k].append(attempt)
            if attempt.error < best[k].error:
                best[k] = attempt
        return new

    def draws(count: int) -> list[NDArray]:
        return list(rng.uniform(robot.lower, robot.upper, (count, len(robot.lower))))

    def missed() -> list[int]:
        return [k for k in range(len(taus)) if not reached[k]]

    # 1. the nearest row (reaches most poses a path passes close to)
    solve([(k, near[k][0].q) for k in missed()], max_iterations=FIRST_ITERATIONS)
    # 2. every other start at once: the other near rows, the neighbours' solutions (or closest
    # attempts: continuation from both sides), the pose's closest attempt and random draws
    jobs = [
        (k, q)
        for k in missed()
        for q in [
            *(s.q for s in near[k][1:]),
            *_neighbours(best, k),
            best[k].q,
            *draws(DRAWS),
        ]
    ]
    solve(jobs, max_iterations=DRAW_ITERATIONS)
    # 3. the closest attempts and the neighbours' best, by least squares and on the distance
    # itself, again beside every pose that came closer
    todo = missed()
    for _ in range(POLISH_ROUNDS):
        before = [b.error for b in best]
        jobs = [(k, q) for k in todo for q in [*_neighbours(best, k), *_closest(attempts[k])]]
        jobs += jobs  # each start both ways: least squares and the distance itself
        closest = np.arange(len(jobs)) >= len(jobs) // 2
        solve(jobs, max_iterations=POLISH_ITERATIONS, patience=POLISH_PATIENCE, closest=closest)
        # again beside a pose that came closer: the closest poses continue along the screw
        better = [k for k, e in enumerate(before) if best[k].error < e - POLISH_GAIN]
        beside = {j for k in better for j in (k - 1, k + 1) if 0 <= j < len(taus)}
        todo = [k for k in sorted(beside) if not reached[k]]
        if not todo:
            break
    return [TauReach(float(t), bool(reached[k]), best[k]) for k, t in enumerate(taus)]


def _closest(attempts: list[IkSolution]) -> list[NDArray]:
    """The configurations of the :data:`POLISHED` closest distinct attempts."""
    out: list[NDArray] = []
    for a in sorted(attempts, key=lambda a: a.error):
        if all(np.abs(a.q - q).max() > 1e-3 for q in out):
            out.append(a.q)
            if len(out) == POLISHED:
                break
    return out


def _neighbours(best: list[IkSolution], k: int) -> list[NDArray]:
    """The best configurations of the taus beside ``k``."""
    return [best[j].q for j in (k - 1, k + 1) if 0 <= j < len(best)]


def _exact(robot: Kinematic, attempt: IkSolution, T: NDArray) -> IkSolution:
    """``attempt`` with its errors recomputed by the robot's own kinematics."""
    T_q = robot.kinematics(attempt.q)[0]
    position = float(np.linalg.norm(T_q[:3, 3] - T[:3, 3]))
    orientation = float(rotation_angle(T_q[:3, :3].T @ T[:3, :3]))
    return IkSolution(attempt.q, position, orientation)


def _nearest_rows(poses: NDArray, rows: NDArray, T: NDArray, count: int) -> list[IkSolution]:
    """The ``count`` rows whose poses are nearest ``T`` (position + 0.1 m/rad orientation),
    nearest first, as attempts."""
    position = np.linalg.norm(poses[:, :3, 3] - T[:3, 3], axis=1)
    orientation = rotation_angle(np.swapaxes(poses[:, :3, :3], 1, 2) @ T[:3, :3])
    order = np.argsort(position + ORIENTATION_WEIGHT * orientation, kind="stable")[:count]
    return [IkSolution(rows[k].copy(), float(position[k]), float(orientation[k])) for k in order]
