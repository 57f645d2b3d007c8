r"""The branch graph: a starting path on the IK branch that stays nearest the screw all the way.

The whole-path optimiser (:mod:`sclerp_qp.planning.path`) refines its starting paths
locally; where the on-screw path lies on another IK branch (or another sheet of the goal's
self-motion) than any of them, it ends far from the screw although every screw pose is
reachable inside the limits. This module samples the branches and picks the best-connected one.

The screw is sampled at ``L + 1`` layers ``tau_k = k / L``. At each layer the batched IK inside
the limits (:func:`~sclerp_qp.ik.batch_ik.batch_ik` on the chain's product of exponentials)
solves ``T(tau_k)`` from random configurations inside the limits, the start and the goal
configurations (a layer keeps the solutions and its one closest attempt: random starts stuck at a
limit are no branch), then once more in a forward and a backward sweep from every node of the
layer before (after): continuation, which follows each branch across the layers, also where it
leaves the reach (a blocked branch's closest attempts continue it). The nodes ``V_k`` of a layer
are its distinct configurations (two within :data:`DISTINCT` of a row's step bound on every joint
are one; the :data:`NODES` of smallest error are kept), each with its error

.. math::

    e(v) = |p(q_v) - p(\tau_k)| + 0.1 \, \angle(R(\tau_k)^T R(q_v)) \quad (\text{m-eq}),

nonzero where the pose is not reached (the forced part). Layer 0 is ``q_start`` alone; the last
layer holds the configurations reaching ``T_goal`` (the goal configurations and the sweeps'). An
edge joins ``a`` in ``V_{k-1}`` and ``b`` in ``V_k`` when the joint line between them fits the
rows the optimiser has for a stretch of the screw, with slack:
``d(a, b) = max_i |q_{b,i} - q_{a,i}| / step_i <= SLACK K / L`` (``K`` the optimiser's
waypoints); its error ``e(a, b)`` is the largest distance of the line's points at
:data:`FRACTIONS` from the stretch ``T([tau_{k-1}, tau_k])`` of the screw (each point at its
nearest of :data:`SCREW_SAMPLES` poses), its cost the travel ``d(a, b)``. The path chosen
minimises the largest error over its nodes and edges first (a bottleneck path: the
connectivity-aware forced deviation of the sampled graph),

.. math::

    B^* = \min_{v_0 \dots v_L} \max_k \max(e(v_k), e(v_{k-1}, v_k)),

by the layered recursion ``V(b) = max(e(b), min_a max(V(a), e(a, b)))``, then the least travel
``sum_k d(v_{k-1}, v_k)`` among the paths within ``B^*`` (a shortest path on the nodes and edges
whose errors are at most ``max(B^*, on-screw tolerance)``). Where no path joins the layers within
the budget (a branch that must jump: the SCARA's elbow flipping through full stretch), every edge
is allowed and judged by its points alone. The rows are joint lines between consecutive nodes at
the step bound, from ``q_start`` exactly: inside the limits, within the step bound, ending at a
configuration that reaches ``T_goal``.

``B^*`` is an upper estimate of the deviation connectivity forces, and can exceed the per-pose
one (:func:`~sclerp_qp.planning.diagnostics.screw_reach`) by far: a pose reachable on some branch
only is not reachable from the start's branch without leaving the screw.

Everything is batched: one IK batch for the first round, one per sweep step (the forward and the
backward sweep together), one forward kinematics batch for all edges' points. A robot without a
product-of-exponentials chain gets no branch path.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from ...geometry.se3 import ORIENTATION_WEIGHT, combined_tolerance
from ...geometry.so3 import pairwise_rotation_angles
from ...ik.batch_ik import batch_ik
from ...ik.pose_loop import Tolerance
from ...robot.poe import PoeChain, poe_chain
from ..joint_line import joint_line
from .problem import OptimizerOptions, PathProblem

LAYERS = 17
"""Sampled screw poses, tau = 0, 1/16, ..., 1 (13 lost the SCARA's case 28, 21 and 31 found
the same paths at 1.5 and 3 times the time; measured)."""

DRAWS = 6
"""Random starts inside the limits per layer in the first round."""

FIRST, SWEEP = (30, 10), (6, 2)
"""IK iteration budget and patience of the first round and of each sweep step (continuation from
a close configuration converges in a few; a blocked one stalls at once)."""

NODES = 8
"""Most nodes kept per layer (the smallest errors first)."""

DISTINCT = 0.5
"""Two solutions closer than this many step bounds on every joint are one node."""

SLACK = 5.0
"""An edge may move ``SLACK`` times the rows the optimiser gives a stretch of the screw on
average, ``waypoints / (LAYERS - 1)`` (the optimiser's
:attr:`~sclerp_qp.OptimizerOptions.waypoints`, from ``PlanOptions.path_optimizer``); generous,
because the optimiser spaces its rows by joint travel, not by tau (near a singularity a short
stretch of the screw takes a long joint motion: the SCARA's elbow near full stretch, measured
8.4 steps in 1/30)."""

FRACTIONS = np.arange(1, 8) / 8.0
"""Points of an edge's joint line whose distance from the screw is its error."""

SCREW_SAMPLES = 5
"""Poses of an interval's stretch of the screw a point's distance is taken to (the nearest)."""


def branch_path(
    problem: PathProblem,
    q_start: NDArray,
    q_goals: list[NDArray] | NDArray,
    rng: np.random.Generator,
    layers: int = LAYERS,
    draws: int = DRAWS,
    waypoints: int = OptimizerOptions.waypoints,
) -> NDArray | None:
    """The branch graph's starting path (N, n) from ``q_start`` to a configuration at ``T_goal``.

    Args:
        problem: The path problem (screw, limits, step bound, tolerances).
        q_start: The start configuration, ``rows[0]`` exactly.
        q_goals: Goal configurations inside the limits (nodes of the last layer).
        rng: Random starts.
        layers: Sampled screw poses (>= 2).
        draws: Random starts per layer.
        waypoints: The optimiser's waypoints ``K`` (the edge budget's scale).

    Returns:
        The rows, or None when the robot has no PoE chain or no path joins the layers.
    """
    chain = poe_chain(problem.robot)
    if chain is None or layers < 2:
        return None
    q_start = np.asarray(q_start, dtype=float)
    lo, hi, step = problem.lower, problem.upper, problem.step
    taus = np.linspace(0.0, 1.0, layers)
    targets = problem.motion.at(taus)
    tol = (problem.position_tolerance, problem.orientation_tolerance)
    goals = np.clip(np.asarray(q_goals, dtype=float).reshape(-1, q_start.size), lo, hi)
    last = layers - 1
    on_screw = combined_tolerance(*tol)

    def solve(index: NDArray, starts: NDArray, budget: tuple[int, int]) -> tuple[NDArray, NDArray]:
        res = batch_ik(
            problem.robot,
            chain,
            targets[index],
            starts,
            *Tolerance(*tol).final,
            max_iterations=budget[0],
            patience=budget[1],
            recheck=False,
        )
        err = res.error
        # the last layer keeps only the configurations that reach the goal
        err = np.where((index == last) & ~res.reaches(*tol), np.inf, err)
        return np.clip(res.q, lo, hi), err

    nodes: list[tuple[NDArray, NDArray]] = [(q_start[None], np.zeros(1))]
    nodes += [(np.empty((0, q_start.size)), np.empty(0)) for _ in range(last)]
    nodes[last] = (goals, np.zeros(len(goals)))

    def merge(index: NDArray, q: NDArray, err: NDArray) -> None:
        for k in np.unique(index):
            mine = index == k
            Q = np.vstack([nodes[k][0], q[mine]])
            E = np.concatenate([nodes[k][1], err[mine]])
            nodes[k] = _distinct(Q, E, step)

    # first round: every inner and the last layer from random draws, the start and the goals;
    # a layer keeps its solutions and its closest attempt (random starts stuck at a limit are
    # no branch)
    seeds = np.vstack([q_start[None], goals])
    per = draws + len(seeds)
    index = np.repeat(np.arange(1, layers), per)
    starts = np.concatenate(
        [np.vstack([rng.uniform(lo, hi, (draws, q_start.size)), seeds]) for _ in range(last)]
    )
    q, err = solve(index, starts, FIRST)
    by_layer = err.reshape(last, per)
    closest = np.zeros_like(by_layer, dtype=bool)
    closest[np.arange(last), np.argmin(by_layer, axis=1)] = True
    keep = (err <= on_screw) | closest.ravel()
    merge(index[keep], q[keep], err[keep])
    # sweeps: each layer from every node of the one before (forward) and after (backward)
    for s in range(1, layers):
        fwd, bwd = s, last - s
        jobs = [(fwd, nodes[fwd - 1][0])]
        if bwd >= 1:
            jobs.append((bwd, nodes[bwd + 1][0]))
        index = np.concatenate([np.full(len(q), k) for k, q in jobs])
        if index.size:
            merge(index, *solve(index, np.vstack([q for _, q in jobs]), SWEEP))
    travel, edge = _edges(problem, chain, nodes, taus)
    path = _best_path(nodes, travel, edge, SLACK * waypoints / last, on_screw)
    if path is None:  # the layers join only by a longer move: judged by its points alone
        path = _best_path(nodes, travel, edge, np.inf, on_screw)
    if path is None:
        return None
    rows = [path[0][None]]
    for a, b in itertools.pairwise(path):
        rows.extend(joint_line(a, b, step)[1:])
    return np.vstack(rows)


def _distinct(Q: NDArray, E: NDArray, step: NDArray) -> tuple[NDArray, NDArray]:
    """The :data:`NODES` distinct configurations of smallest error (finite ones only)."""
    keep: list[int] = []
    for i in np.argsort(E, kind="stable"):
        if not np.isfinite(E[i]) or len(keep) == NODES:
            break
        if not keep or np.min(np.max(np.abs(Q[keep] - Q[i]) / step, axis=1)) > DISTINCT:
            keep.append(int(i))
    return Q[keep], E[keep]


def _edges(
    problem: PathProblem,
    chain: PoeChain,
    nodes: list[tuple[NDArray, NDArray]],
    taus: NDArray,
) -> tuple[list[NDArray], list[NDArray]]:
    """Per interval k, every edge's travel ``d(a, b)`` (steps) and error ``e(a, b)`` (m-eq), both
    (|V_k|, |V_k+1|): the worst of its joint line's points at :data:`FRACTIONS`, each at its
    nearest of :data:`SCREW_SAMPLES` poses of the interval's stretch of the screw."""
    step, L = problem.step, len(nodes) - 1
    travel, points = [], []
    for k in range(1, L + 1):
        A, Bq = nodes[k - 1][0], nodes[k][0]
        travel.append(np.max(np.abs(Bq[None] - A[:, None]) / step, axis=2))
        line = A[None, :, None] + FRACTIONS[:, None, None, None] * (
            Bq[None, None] - A[None, :, None]
        )
        points.append(line.reshape(-1, A.shape[1]))
    T_all = chain.fk(np.vstack(points))
    edge, offset = [], 0
    for k in range(L):
        shape = travel[k].shape
        count = len(FRACTIONS) * shape[0] * shape[1]
        T_q = T_all[offset : offset + count]
        offset += count
        T_s = problem.motion.at(np.linspace(taus[k], taus[k + 1], SCREW_SAMPLES))
        d = np.linalg.norm(T_q[:, None, :3, 3] - T_s[None, :, :3, 3], axis=2)
        d += ORIENTATION_WEIGHT * pairwise_rotation_angles(T_q[:, :3, :3], T_s[:, :3, :3])
        edge.append(d.min(axis=1).reshape(len(FRACTIONS), *shape).max(axis=0))
    return travel, edge


def _best_path(
    nodes: list[tuple[NDArray, NDArray]],
    travel: list[NDArray],
    edge: list[NDArray],
    budget: float,
    on_screw: float,
) -> list[NDArray] | None:
    """The nodes of the bottleneck path over the edges within ``budget`` steps, the least travel
    among those within its error (or ``on_screw``); None if no such path joins the layers."""
    L = len(nodes) - 1
    travel = [np.where(d <= budget, d, np.inf) for d in travel]
    # bottleneck: V(b) = max(e(b), min_a max(V(a), e(a, b))) over the feasible edges
    value = nodes[0][1]
    for k in range(1, L + 1):
        through = np.maximum(value[:, None], edge[k - 1])
        through = np.where(np.isfinite(travel[k - 1]), through, np.inf)
        value = np.maximum(nodes[k][1], through.min(axis=0, initial=np.inf))
    best = float(value.min(initial=np.inf))
    if not np.isfinite(best):
        return None
    # least travel over the nodes and edges within the bottleneck (or the on-screw tolerance)
    limit = max(best, on_screw) * (1.0 + 1e-9)
    cost = np.where(nodes[0][1] <= limit, 0.0, np.inf)
    choice = []
    for k in range(1, L + 1):
        ok = (edge[k - 1] <= limit) & (nodes[k][1] <= limit)[None]
        total = np.where(ok, cost[:, None] + travel[k - 1], np.inf)
        choice.append(np.argmin(total, axis=0))
        cost = total.min(axis=0, initial=np.inf)
    if not np.isfinite(cost.min(initial=np.inf)):
        return None
    picks = [int(np.argmin(cost))]
    for k in range(L, 0, -1):
        picks.append(int(choice[k - 1][picks[-1]]))
    picks.reverse()
    return [nodes[k][0][i] for k, i in enumerate(picks)]
