"""The search for a whole path's waypoint configurations: key waypoints, a layered graph, fill,
refine.

1. **Key waypoints** every :attr:`SearchSettings.key_every` waypoints (and the last): their IK
   solutions inside the limits from random starts, spread along their self-motions
   (:func:`~.waypoint_ik.key_solutions`), each measured for clearance.
2. **The graph** over the key layers (:mod:`.graph`): an edge joins two keys' solutions whose
   every joint moves at most ``gap · step · KEY_REACH`` (``gap`` waypoints apart, ``step`` the
   waypoint step); its cost is the motion, a node's its penetration of the clearance. The free
   start is any solution of the first waypoint; a given start is the only one.
3. **Fill** the waypoints between keys on the chosen path: each from the joint-space
   interpolation of its two keys' configurations, put on its pose (:func:`~.waypoint_ik.converge`).
4. **Refine** the whole path (:func:`~.refine.refine`): the waypoint steps, the limits and the
   clearance held, the self-motion moved where they are not.
5. Where the refined path still fails, the key solutions the path chose around the failing
   waypoints are barred (their cost raised by :data:`BARRED`) and steps 2-4 run again (at most
   :attr:`SearchSettings.rounds` times).

What comes out is the best path found (fewest failing waypoints) and, for each waypoint, whether
it is reached, clear and within its step from the one before.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...geometry.so3 import rotation_angle
from ...robot.kinematic import Kinematic
from ...robot.poe import PoeChain
from .clearance import BatchClearance
from .graph import LayeredPath, edge_costs, node_costs, shortest_path
from .refine import Refined, RefineSettings, refine
from .waypoint_ik import Tolerances, converge, distinct, propagate, self_motion, walked_solutions

KEY_REACH = 1.0
"""The share of ``gap · step`` an edge between two key solutions may move a joint: on average
the waypoints between then move at most ``step`` (the fill and refinement check each)."""

KEY_TRANSLATION, KEY_ROTATION = 0.04, 0.35
"""Keys are at most this far apart along the path (m, rad of the hand's turn), and at most
:attr:`SearchSettings.key_every` waypoints."""

LAZY = 25
"""The most graph searches of one round, each barring the edges whose fill collides."""

NEIGHBOURHOOD = 0.15
"""Edges between key solutions within this (rad or m, every joint) of a colliding edge's two
ends are barred with it."""

HUB_EVERY = 4
"""Every this many keys, a hub: its solutions' self-motions are walked and carried around."""

DENSIFY_MARGIN = 3
"""Keys on either side of the failing ones whose self-motions are walked too."""

DENSIFY_SEEDS = 8
"""Solutions a key whose self-motions are walked when densifying."""

DENSIFY_WALK = 2
"""A densifying walk is this many times as long as the first walks."""

RECONFIGURATION_COST = 1e3
"""Nodes at or above this cost (unreached, barred) seed no walk."""

BARRED = 1e4
"""The extra cost of a key solution the path chose around a waypoint that failed after
refinement (above a reconfiguration's, below an unreached pose's)."""


class SearchSettings(NamedTuple):
    """How the search works.

    Attributes:
        step: (n,) the largest change of each joint between consecutive waypoints.
        clearance: The distance every watched pair keeps (m).
        tolerances: When a configuration is on its waypoint's pose.
        key_every: Waypoints between key waypoints.
        starts: Random IK starts a key waypoint.
        spacing: The self-motion walk's step (rad or m).
        walk: Steps of the self-motion walk each way.
        rounds: The most graph-fill-refine rounds.
        refine_iterations: QPs a refinement at most.
        cell: Key solutions closer than this (rad or m, every joint) count as one.
    """

    step: NDArray
    clearance: float
    tolerances: Tolerances
    key_every: int = 8
    starts: int = 8
    spacing: float = 0.15
    walk: int = 12
    rounds: int = 3
    refine_iterations: int = 8
    cell: float = 0.1


class Search(NamedTuple):
    """The best waypoint configurations found, and how each waypoint fares.

    Attributes:
        q: (N, n) a configuration of every waypoint.
        refined: The refinement's account of ``q`` (reached, clearance, steps).
        keys: The key waypoints' indices.
        layers: The key waypoints' solutions (one (M_k, n) array each).
        path: The graph path of the last round.
        rounds: The rounds run.
    """

    q: NDArray
    refined: Refined
    keys: NDArray
    layers: list[NDArray]
    path: LayeredPath
    rounds: int

    def failing(self, clearance: float) -> NDArray:
        """(N,) True where a waypoint is not reached, not clear, or too far from the one
        before."""
        bad = ~self.refined.reached | (self.refined.clearance < clearance)
        bad[1:] |= self.refined.steps > 1.0 + 1e-9
        return bad


def search(
    robot: Kinematic,
    chain: PoeChain,
    poses: NDArray,
    settings: SearchSettings,
    rng: np.random.Generator,
    clear: BatchClearance | None = None,
    q_first: NDArray | None = None,
) -> Search:
    """Search waypoint configurations for ``poses`` (N, 4, 4) (module docstring).

    Args:
        robot: The robot (limits).
        chain: Its PoE chain.
        poses: The waypoints ``T_world_ee``.
        settings: The search's settings.
        rng: The random starts' generator.
        clear: The watched geom pairs, or None without obstacles.
        q_first: The configuration of the first waypoint when the path starts from a given one
            (it is then the only start); None: the free start.
    """
    lower, upper = np.asarray(robot.lower, float), np.asarray(robot.upper, float)
    N, n = len(poses), len(lower)
    keys = np.unique(np.append(np.arange(0, N, _key_every(poses, settings.key_every)), N - 1))
    layers = _key_layers(robot, chain, poses[keys], settings, rng, q_first)
    keep = settings.clearance + 1e-3
    costs, near = [], []
    for k, layer in enumerate(layers):
        if len(layer) == 0:  # no solution found: a stand-in the graph can pass, at a cost
            layers[k] = np.clip(np.zeros((1, n)), lower, upper)
            costs.append(node_costs(np.zeros(1, bool), np.full(1, np.inf), keep))
        else:
            costs.append(np.zeros(0))
        near.append(np.inf)
    _measure(layers, costs, near, range(len(layers)), clear, keep)
    bounds = [settings.step * gap * KEY_REACH for gap in np.diff(keys)]
    refine_settings = RefineSettings(
        settings.step,
        settings.clearance,
        settings.tolerances.position,
        settings.tolerances.orientation,
        iterations=settings.refine_iterations,
        fixed_first=q_first is not None,
    )
    barred: set[tuple[int, int]] = set()
    densified: set[int] = set()
    best: Search | None = None
    rounds = 0
    edges = [edge_costs(layers[k], layers[k + 1], bounds[k]) for k in range(len(keys) - 1)]
    for rounds in range(1, settings.rounds + 1):
        path, Q = _clear_path(
            chain, lower, upper, poses, keys, layers, costs, edges, settings, clear, keep
        )
        refined = refine(chain, lower, upper, poses, Q, refine_settings, clear)
        found = Search(refined.q, refined, keys, layers, path, rounds)
        bad = found.failing(settings.clearance)
        if best is None or bad.sum() < best.failing(settings.clearance).sum():
            best = found
        if not bad.any():
            break
        # around the failing waypoints: bar the key solutions the path chose, and walk the
        # self-motions of those keys' solutions to give the graph more to choose from
        interval = np.minimum(
            np.searchsorted(keys, np.flatnonzero(bad), side="right") - 1, len(keys) - 2
        )
        picked = {(int(k), int(path.nodes[k])) for i in interval for k in (i, i + 1)}
        picked -= {(0, int(path.nodes[0]))} if q_first is not None else set()
        for k, j in picked - barred:
            costs[k][j] += BARRED
        barred |= picked
        region = (
            set(
                range(
                    max(int(interval.min()) - DENSIFY_MARGIN, 0 if q_first is None else 1),
                    min(int(interval.max()) + 2 + DENSIFY_MARGIN, len(keys)),
                )
            )
            - densified
        )
        if not region and picked <= barred:
            break
        _densify(chain, lower, upper, poses[keys], layers, costs, sorted(region), settings)
        _measure(layers, costs, near, sorted(region), clear, keep)
        for k in range(len(edges)):
            edges[k] = _grown(edges[k], layers[k], layers[k + 1], bounds[k])
        densified |= region
    assert best is not None
    return best._replace(rounds=rounds)


def _key_every(poses: NDArray, most: int) -> int:
    """Waypoints between keys: at most ``most``, and few enough that the hand moves at most
    :data:`KEY_TRANSLATION` and turns at most :data:`KEY_ROTATION` between keys (at the
    median spacing of the waypoints)."""
    if len(poses) < 2:
        return 1
    dp = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    dw = rotation_angle(np.swapaxes(poses[:-1, :3, :3], 1, 2) @ poses[1:, :3, :3])
    spacing = min(
        KEY_TRANSLATION / max(float(np.median(dp)), 1e-12),
        KEY_ROTATION / max(float(np.median(dw)), 1e-12),
    )
    return int(np.clip(np.floor(spacing), 1, most))


def _clear_path(
    chain: PoeChain,
    lower: NDArray,
    upper: NDArray,
    poses: NDArray,
    keys: NDArray,
    layers: list[NDArray],
    costs: list[NDArray],
    edges: list[NDArray],
    settings: SearchSettings,
    clear: BatchClearance | None,
    keep: float,
) -> tuple[LayeredPath, NDArray]:
    """The graph's path and its filled waypoints, the edges checked lazily: where a filled
    waypoint between two keys comes within ``keep`` of an obstacle, the edges between the two
    chosen key solutions' neighbourhoods (:data:`NEIGHBOURHOOD`) are barred (``edges`` raised
    by :data:`BARRED`) and the graph searched again, at most :data:`LAZY` times."""
    for _ in range(LAZY):
        path = shortest_path(costs, edges)
        chosen = [layers[k][j] for k, j in enumerate(path.nodes)]
        Q = _fill(chain, lower, upper, poses, keys, chosen, settings.tolerances)
        if clear is None:
            return path, Q
        d = _smallest(clear, Q, keep)
        bad = np.flatnonzero(d < keep)
        bad = bad[~np.isin(bad, keys)]  # the keys' own costs already count
        if bad.size == 0:
            return path, Q
        for k in np.unique(np.searchsorted(keys, bad) - 1):
            a = np.abs(layers[k] - chosen[k]).max(axis=1) <= NEIGHBOURHOOD
            b = np.abs(layers[k + 1] - chosen[k + 1]).max(axis=1) <= NEIGHBOURHOOD
            edges[k] = edges[k] + np.where(a[:, None] & b[None, :], BARRED, 0.0)
    return path, Q


def _grown(edge: NDArray, a: NDArray, b: NDArray, bound: NDArray) -> NDArray:
    """An interval's edge costs with rows and columns for the nodes added since (their extra
    costs 0)."""
    if edge.shape == (len(a), len(b)):
        return edge
    out = edge_costs(a, b, bound)
    out[: edge.shape[0], : edge.shape[1]] = edge
    return out


def _hubs(
    chain: PoeChain,
    lower: NDArray,
    upper: NDArray,
    poses: NDArray,
    layers: list[NDArray],
    settings: SearchSettings,
) -> None:
    """Spread the solutions of every :data:`HUB_EVERY`-th key along their self-motions (from up
    to :data:`DENSIFY_SEEDS` of them) and carry the new ones to the keys around, half-way to the
    next hub on either side: the middle of a path gets configurations its two ends' tracks do
    not pass through (a path may have to swing the elbow over an obstacle there)."""
    K = len(layers)
    hubs = [k for k in range(HUB_EVERY // 2, K - 1, HUB_EVERY) if len(layers[k])]
    if not hubs:
        return
    seeds = [layers[k][_spread(layers[k], DENSIFY_SEEDS)] for k in hubs]
    owner = np.repeat(np.arange(len(hubs)), [len(q) for q in seeds])
    hub_poses = poses[np.array(hubs)[owner]]
    walked, ok = self_motion(
        chain,
        lower,
        upper,
        hub_poses,
        np.vstack(seeds),
        settings.tolerances,
        settings.spacing,
        settings.walk,
    )
    reach = HUB_EVERY // 2
    runs = []
    for i, k in enumerate(hubs):
        new = walked[:, owner == i][ok[:, owner == i]]
        new = new[distinct(new, settings.cell)]
        layers[k] = np.vstack([layers[k], new])
        after = poses[k : min(k + reach, K - 1) + 1]
        before = poses[max(k - reach, 0) : k + 1][::-1]
        runs.append((k, 1, after, new))
        runs.append((k, -1, before, new))
    width = max(len(p) for _, _, p, _ in runs)
    padded = [
        (np.concatenate([p, np.repeat(p[-1:], width - len(p), axis=0)]), q) for _, _, p, q in runs
    ]
    carried = propagate(chain, lower, upper, padded, settings.tolerances)
    for (k, sign, p, _), out in zip(runs, carried, strict=True):
        for step in range(1, len(p)):
            layers[k + sign * step] = np.vstack([layers[k + sign * step], out[step]])


def _spread(layer: NDArray, count: int) -> NDArray:
    """The indices of up to ``count`` configurations of ``layer`` spread over its first
    joint's range."""
    order = np.argsort(layer[:, 0])
    pick = np.linspace(0, len(layer) - 1, min(count, len(layer))).round().astype(int)
    return order[pick]


def _measure(
    layers: list[NDArray],
    costs: list[NDArray],
    near: list[float],
    which,
    clear: BatchClearance | None,
    keep: float,
) -> None:
    """Append the costs of the nodes of layers ``which`` that have none yet (``layers[k]``
    beyond ``len(costs[k])``): their penetration of ``keep``, all layers measured at once;
    ``near[k]`` becomes the smallest distance of a node of layer k seen."""
    which = list(which)
    fresh = [layers[k][len(costs[k]) :] for k in which]
    sizes = np.cumsum([0] + [len(f) for f in fresh])
    if sizes[-1] == 0:
        return
    if clear is None:
        d = np.full(sizes[-1], np.inf)
    else:
        d = _smallest(clear, np.vstack(fresh), keep)
    for i, k in enumerate(which):
        mine = d[sizes[i] : sizes[i + 1]]
        costs[k] = np.concatenate([costs[k], node_costs(np.ones(len(mine), bool), mine, keep)])
        near[k] = min(near[k], float(mine.min(initial=np.inf)))


def _densify(
    chain: PoeChain,
    lower: NDArray,
    upper: NDArray,
    poses: NDArray,
    layers: list[NDArray],
    costs: list[NDArray],
    region: list[int],
    settings: SearchSettings,
) -> None:
    """Walk the self-motions of up to :data:`DENSIFY_SEEDS` solutions of each key in
    ``region`` and add the distinct new configurations to those layers."""
    if not region:
        return
    seeds, owner = [], []
    for k in region:
        layer = layers[k][np.isfinite(costs[k]) & (costs[k] < RECONFIGURATION_COST)]
        seeds.append(layer[_spread(layer, DENSIFY_SEEDS)] if len(layer) else layer)
        owner += [k] * len(seeds[-1])
    if not owner:
        return
    owner_ = np.array(owner)
    walked, ok = self_motion(
        chain,
        lower,
        upper,
        poses[owner_],
        np.vstack(seeds),
        settings.tolerances,
        settings.spacing,
        DENSIFY_WALK * settings.walk,
    )
    for k in region:
        new = walked[:, owner_ == k][ok[:, owner_ == k]]
        if len(new) == 0:
            continue
        merged = np.vstack([layers[k], new])
        keep = distinct(merged, settings.cell)
        layers[k] = np.vstack([layers[k], merged[keep[keep >= len(layers[k])]]])


def _key_layers(
    robot: Kinematic,
    chain: PoeChain,
    poses: NDArray,
    settings: SearchSettings,
    rng: np.random.Generator,
    q_first: NDArray | None,
) -> list[NDArray]:
    """Solutions of the key poses: the first and last poses' IK solutions spread along their
    self-motions, carried along the keys forward from the first and backward from the last, the
    distinct ones of both kept. With ``q_first`` it is carried too, and is the first key's only
    solution."""
    lower, upper = np.asarray(robot.lower, float), np.asarray(robot.upper, float)
    n, tol = len(lower), settings.tolerances
    starts = rng.uniform(lower, upper, (2, settings.starts, n))
    first, last = walked_solutions(
        robot, chain, poses[[0, -1]], starts, tol, settings.spacing, settings.walk
    )
    if q_first is not None:  # the given start first, the others only carried along
        first = np.vstack([np.asarray(q_first, float)[None], first])
    forward, backward = propagate(chain, lower, upper, [(poses, first), (poses[::-1], last)], tol)
    backward = backward[::-1]
    layers = [np.vstack([a, b]) for a, b in zip(forward, backward, strict=True)]
    _hubs(chain, lower, upper, poses, layers, settings)
    layers = [q[distinct(q, settings.cell)] for q in layers]
    if q_first is not None:
        layers[0] = np.asarray(q_first, float)[None]
    return layers


def _smallest(clear: BatchClearance, Q: NDArray, keep: float) -> NDArray:
    c = clear.clearances(Q, keep + 0.05)
    return np.minimum(c.obstacle, c.self)


def _fill(
    chain: PoeChain,
    lower: NDArray,
    upper: NDArray,
    poses: NDArray,
    keys: NDArray,
    chosen: list[NDArray],
    tol: Tolerances,
) -> NDArray:
    """Every waypoint's configuration: the keys' chosen ones, and between them each waypoint
    from the joint-space interpolation of its two keys', put on its pose."""
    N, n = len(poses), len(lower)
    Q = np.empty((N, n))
    K = np.asarray(chosen)
    Q[keys] = K
    fine = np.setdiff1d(np.arange(N), keys)
    if fine.size:
        k = np.searchsorted(keys, fine) - 1
        t = ((fine - keys[k]) / (keys[k + 1] - keys[k]))[:, None]
        seeds = (1.0 - t) * K[k] + t * K[k + 1]
        Q[fine] = converge(chain, lower, upper, poses[fine], seeds, tol)[0]
    return Q
