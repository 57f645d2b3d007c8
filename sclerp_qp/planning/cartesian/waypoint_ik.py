r"""IK solutions of many waypoints at once: batched Gauss-Newton steps, and the self-motion.

Every solve is a damped Gauss-Newton step on the world-frame pose error inside the joint limits,
the batched IK's step (:func:`~sclerp_qp.ik.batch_ik.box_step`), on the chain's product of
exponentials (equal to MuJoCo's kinematics to 1e-9), for many (configuration, pose) problems at
once:

- :func:`converge` polishes configurations that are near their poses (a joint-space
  interpolation between two waypoints' solutions, a step along the self-motion);
- :func:`self_motion` walks the *self-motion* of a redundant arm, the curve of configurations
  that hold one pose: a step along the null space of the pose Jacobian, then back onto the pose,
  again and again. From a few IK solutions it gives many, evenly spread along their curves,
  where random restarts of an IK crowd around a few;
- :func:`walked_solutions` gives the solutions of some waypoints: the batched IK from random starts
  (:func:`~sclerp_qp.ik.batch_ik.batch_ik`), their self-motions, and the distinct ones kept.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...geometry.so3 import cross, rotation_vectors
from ...ik.batch_ik import (
    LSQ_ORIENTATION_WEIGHT,
    MAX_JOINT_STEP,
    MAX_ROTATION,
    batch_ik,
    box_step,
)
from ...robot.kinematic import Kinematic
from ...robot.poe import PoeChain

STALL = 0.9
""":func:`converge` stops a row whose step leaves more than this share of its error (a joint
pressed on its limit, a singularity)."""

DISTINCT = 0.02
"""Solutions of one waypoint closer than this (rad or m, every joint) count as one."""


class Tolerances(NamedTuple):
    """When a configuration is on its pose.

    Attributes:
        position: Position error (m).
        orientation: Orientation error (rad).
        iterations: The most Gauss-Newton steps of :func:`converge`.
    """

    position: float
    orientation: float
    iterations: int = 6


def pose_jacobians(chain: PoeChain, Q: NDArray) -> tuple[NDArray, NDArray]:
    """``(T, J)``: the poses (B, 4, 4) of ``Q`` (B, n) and their end-effector point Jacobians
    (B, 6, n), rows ``[v_ee; ω]`` in world axes (``J_v - [p] J_ω`` from the spatial Jacobian)."""
    T, J = chain.kinematics(Q)
    J[:, :3] -= np.swapaxes(cross(T[:, None, :3, 3], np.swapaxes(J[:, 3:], 1, 2)), 1, 2)
    return T, J


def pose_errors(T: NDArray, targets: NDArray) -> NDArray:
    """(B, 6) the world-frame errors ``[p_t - p; log(R_t R^T)]`` of poses ``T`` from
    ``targets`` ((B, 4, 4) or one (4, 4))."""
    dp = targets[..., :3, 3] - T[:, :3, 3]
    dw = rotation_vectors(targets[..., :3, :3] @ np.swapaxes(T[:, :3, :3], 1, 2))
    return np.concatenate([dp, dw], axis=1)


def converge(
    chain: PoeChain,
    lower: NDArray,
    upper: NDArray,
    targets: NDArray,
    Q: NDArray,
    tol: Tolerances,
) -> tuple[NDArray, NDArray]:
    """Gauss-Newton steps from ``Q`` (S, n) to ``targets`` ((S, 4, 4) or one (4, 4)) inside the
    limits; a row stops once within the tolerances or when a step leaves more than
    :data:`STALL` of its error (``|dp| + 0.1 |dω|``). Returns the configurations and which are
    within the tolerances."""
    Q = np.array(Q, dtype=float)
    S = len(Q)
    targets = np.broadcast_to(targets, (S, 4, 4))
    hit = np.zeros(S, dtype=bool)
    previous = np.full(S, np.inf)
    active = np.arange(S)
    w2 = np.array([1.0, 1.0, 1.0] + [LSQ_ORIENTATION_WEIGHT**2] * 3)
    for k in range(tol.iterations + 1):
        q = Q[active]
        T, J = pose_jacobians(chain, q)
        e = pose_errors(T, targets[active])
        ep, ew = np.linalg.norm(e[:, :3], axis=1), np.linalg.norm(e[:, 3:], axis=1)
        done = (ep <= tol.position) & (ew <= tol.orientation)
        hit[active] = done
        error = ep + 0.1 * ew
        going = ~done & (error < STALL * previous[active])
        previous[active] = error
        if k == tol.iterations or not going.any():
            break
        active, q, e, ew, J = active[going], q[going], e[going], ew[going], J[going]
        e[:, 3:] *= np.minimum(1.0, MAX_ROTATION / np.maximum(ew, 1e-12))[:, None]
        lb = np.maximum(lower - q, -MAX_JOINT_STEP)
        ub = np.minimum(upper - q, MAX_JOINT_STEP)
        Q[active] = np.clip(q + box_step(J, e, w2, lb, ub), lower, upper)
    return Q, hit


def self_motion(
    chain: PoeChain,
    lower: NDArray,
    upper: NDArray,
    targets: NDArray,
    Q: NDArray,
    tol: Tolerances,
    spacing: float = 0.1,
    count: int = 30,
) -> tuple[NDArray, NDArray]:
    """Walk each configuration's self-motion: the configurations that hold its pose.

    From ``Q[b]`` (at ``targets[b]``) both ways along the null space of the pose Jacobian (its
    last right singular vector, kept pointing the way of the step before), ``spacing`` (rad or
    m, the fastest joint) a step, each step put back on the pose by :func:`converge`. A walk
    stops where the pose is lost (a joint limit, a singularity). An arm without redundancy has
    nothing to walk.

    Returns:
        ``(q, ok)``: (2 count, B, n) the configurations walked (one way, then the other) and
        (2 count, B) whether each is on its pose.
    """
    Q = np.asarray(Q, dtype=float)
    B, n = Q.shape
    out = np.zeros((2 * count, B, n))
    ok = np.zeros((2 * count, B), dtype=bool)
    if n <= 6 or B == 0:
        return out, ok
    w = np.array([1.0, 1.0, 1.0] + [LSQ_ORIENTATION_WEIGHT] * 3)
    for side, sign in enumerate((1.0, -1.0)):
        q, alive = Q.copy(), np.ones(B, dtype=bool)
        previous = None
        for k in range(count):
            J = pose_jacobians(chain, q)[1]
            v = np.linalg.svd(J * w[None, :, None])[2][:, -1]  # (B, n)
            if previous is None:
                v *= sign
            else:
                v *= np.where(np.einsum("bi,bi->b", v, previous) < 0.0, -1.0, 1.0)[:, None]
            previous = v
            v = v / np.maximum(np.abs(v).max(axis=1, keepdims=True), 1e-12)
            q, hit = converge(
                chain, lower, upper, targets, np.clip(q + spacing * v, lower, upper), tol
            )
            alive &= hit
            out[side * count + k], ok[side * count + k] = q, alive
    return out, ok


def distinct(Q: NDArray, within: float = DISTINCT) -> NDArray:
    """The indices of one configuration of ``Q`` (M, n) in each cell of a grid of side
    ``within`` (rad or m): near-duplicates merged (two within ``within`` of each other may still
    fall in neighbouring cells), in the order of ``Q``."""
    if len(Q) == 0:
        return np.zeros(0, dtype=np.intp)
    cells = np.floor(np.asarray(Q) / within).astype(np.int64)
    first = np.unique(cells, axis=0, return_index=True)[1]
    return np.sort(first)


def walked_solutions(
    robot: Kinematic,
    chain: PoeChain,
    poses: NDArray,
    starts: NDArray,
    tol: Tolerances,
    spacing: float,
    count: int,
) -> list[NDArray]:
    """Distinct IK solutions inside the limits of each pose of ``poses`` (K, 4, 4): the batched
    IK from ``starts`` (K, S, n), then each solution's self-motion walked (:func:`self_motion`,
    ``count`` steps of ``spacing`` each way), all poses at once. Returns one (M_k, n) array a
    pose, empty when no start reaches it."""
    K, S, n = starts.shape
    lower, upper = np.asarray(robot.lower, float), np.asarray(robot.upper, float)
    found = batch_ik(
        robot,
        chain,
        np.repeat(poses, S, axis=0),
        starts.reshape(-1, n),
        tol.position,
        tol.orientation,
        max_iterations=60,
        recheck=False,
    )
    hit = found.reaches(tol.position, tol.orientation).reshape(K, S)
    seeds = [found.q.reshape(K, S, n)[k][hit[k]] for k in range(K)]
    seeds = [q[distinct(q)] for q in seeds]
    owner = np.repeat(np.arange(K), [len(q) for q in seeds])
    if owner.size == 0:
        return [np.zeros((0, n)) for _ in range(K)]
    walked, ok = self_motion(
        chain, lower, upper, poses[owner], np.vstack(seeds), tol, spacing, count
    )
    out = []
    for k in range(K):
        mine = owner == k
        q = np.vstack([seeds[k], walked[:, mine][ok[:, mine]]])
        out.append(q[distinct(q)])
    return out


def propagate(
    chain: PoeChain,
    lower: NDArray,
    upper: NDArray,
    runs: list[tuple[NDArray, NDArray]],
    tol: Tolerances,
) -> list[list[NDArray]]:
    """Carry configurations along pose sequences, all runs at once.

    Each run is ``(poses (K_r, 4, 4), Q (M, n))`` with ``Q`` on ``poses[0]``; each step puts the
    configurations of pose k on pose k + 1 (:func:`converge`), dropping those that lose it, until
    the run's last pose. Returns, per run, the configurations at each of its poses.
    """
    K = max(len(poses) for poses, _ in runs)
    label = np.concatenate([np.full(len(Q), r) for r, (_, Q) in enumerate(runs)]).astype(np.intp)
    q = np.vstack([np.asarray(Q, dtype=float) for _, Q in runs])
    lengths = np.array([len(poses) for poses, _ in runs])
    out = [[Q] for _, Q in runs]
    for k in range(1, K):
        going = lengths[label] > k
        q, label = q[going], label[going]
        if len(q):
            targets = np.stack([runs[r][0][k] for r in label])
            q, hit = converge(chain, lower, upper, targets, q, tol)
            q, label = q[hit], label[hit]
        for r in range(len(runs)):
            if lengths[r] > k:
                out[r].append(q[label == r])
    return out
