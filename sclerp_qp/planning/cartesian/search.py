"""The search for a whole path's waypoint configurations: key waypoints, a layered graph, fill,
refine.

1. **Key waypoints** (:mod:`.keys`): at most :attr:`SearchSettings.key_every` apart; their IK
   solutions inside the limits spread along their self-motions and carried along the keys, each
   measured for clearance.
2. **The graph** over the key layers (:mod:`.graph`): an edge joins two keys' solutions whose
   every joint moves at most ``gap · step · KEY_REACH`` (``gap`` waypoints apart, ``step`` the
   waypoint step); its cost is the motion, a node's its penetration of the clearance. The free
   start is any solution of the first waypoint; a given start is the only one.
3. **Fill** the waypoints between keys on the chosen path, each from the joint-space
   interpolation of its two keys' configurations, put on its pose
   (:func:`~.waypoint_ik.converge`); the edges are checked lazily: where a filled waypoint
   collides, the edges between the neighbourhoods of the two key solutions are barred and the
   graph searched again.
4. **Refine** the whole path (:func:`~.refine.refine`): the waypoint steps, the limits and the
   clearance held, the self-motion moved where they are not.
5. Where the refined path still fails, the key solutions the path chose around the failing
   waypoints are barred (their cost raised by :data:`BARRED`), the self-motions of the keys
   around walked further (:func:`~.keys.densify`), and steps 2-4 run again (at most
   :attr:`SearchSettings.rounds` times).

What comes out is the best path found (fewest failing waypoints) and, for each waypoint, whether
it is reached, clear and within its step from the one before.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...robot.kinematic import Kinematic
from ...robot.poe import PoeChain
from .clearance import BatchClearance
from .graph import LayeredPath, edge_costs, node_costs, shortest_path
from .keys import densify, key_every, key_layers
from .refine import Refined, RefineSettings, refine
from .waypoint_ik import Tolerances, converge

KEY_REACH = 1.0
"""The share of ``gap · step`` an edge between two key solutions may move a joint: on average
the waypoints between then move at most ``step`` (the fill and refinement check each)."""


LAZY = 25
"""The most graph searches of one round, each barring the edges whose fill collides."""

NEIGHBOURHOOD = 0.15
"""Edges between key solutions within this (rad or m, every joint) of a colliding edge's two
ends are barred with it."""


DENSIFY_MARGIN = 3
"""Keys on either side of the failing ones whose self-motions are walked too."""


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
    spacing: float = 0.2
    walk: int = 8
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
    keys = np.unique(np.append(np.arange(0, N, key_every(poses, settings.key_every)), N - 1))
    layers = key_layers(robot, chain, poses[keys], settings, rng, q_first)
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
    fills = _Fills(
        chain, lower, upper, poses, keys, layers, settings.tolerances, settings.step, clear, keep
    )
    for rounds in range(1, settings.rounds + 1):
        path, Q = _clear_path(fills, layers, costs, edges)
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
        densify(chain, lower, upper, poses[keys], layers, costs, sorted(region), settings)
        _measure(layers, costs, near, sorted(region), clear, keep)
        for k in range(len(edges)):
            edges[k] = _grown(edges[k], layers[k], layers[k + 1], bounds[k])
        densified |= region
    assert best is not None
    return best._replace(rounds=rounds)


def _clear_path(
    fills: _Fills,
    layers: list[NDArray],
    costs: list[NDArray],
    edges: list[NDArray],
) -> tuple[LayeredPath, NDArray]:
    """The graph's path and its filled waypoints, the edges checked lazily: where the
    waypoints filled between two keys are not all on their poses, within their steps and clear
    (:class:`_Fills`), the edges between the two chosen key solutions' neighbourhoods
    (:data:`NEIGHBOURHOOD`) are barred (``edges`` raised by :data:`BARRED`) and the graph
    searched again, at most :data:`LAZY` times."""
    for _ in range(LAZY):
        path = shortest_path(costs, edges)
        Q, sound = fills.of(path.nodes)
        bad = [k for k, ok in enumerate(sound) if not ok]
        if not bad:
            return path, Q
        for k in bad:
            a = np.abs(layers[k] - layers[k][path.nodes[k]]).max(axis=1) <= NEIGHBOURHOOD
            b = np.abs(layers[k + 1] - layers[k + 1][path.nodes[k + 1]]).max(axis=1)
            edges[k] = edges[k] + np.where(a[:, None] & (b <= NEIGHBOURHOOD)[None, :], BARRED, 0.0)
    return path, Q


class _Fills:
    """The waypoints between two keys filled for an edge of the graph, each edge once
    (:func:`~.waypoint_ik.converge` from the joint-space interpolation of its two key
    solutions; the intervals of a path at once), and whether the edge is sound: every filled
    waypoint on its pose and clear (``keep``), every joint within ``step`` from waypoint to
    waypoint, the keys included."""

    def __init__(self, chain, lower, upper, poses, keys, layers, tol, step, clear, keep) -> None:
        self.chain, self.lower, self.upper, self.poses = chain, lower, upper, poses
        self.keys, self.layers, self.tol, self.step = keys, layers, tol, step
        self.clear, self.keep = clear, keep
        self._done: dict[tuple[int, int, int], tuple[NDArray, bool]] = {}

    def of(self, nodes: NDArray) -> tuple[NDArray, list[bool]]:
        """Every waypoint's configuration along the key solutions ``nodes``, and whether each
        interval between keys is sound."""
        wanted = [(k, int(nodes[k]), int(nodes[k + 1])) for k in range(len(nodes) - 1)]
        self._fill([w for w in wanted if w not in self._done])
        Q = np.empty((len(self.poses), len(self.lower)))
        for k, j in enumerate(nodes):
            Q[self.keys[k]] = self.layers[k][j]
        for k, a, b in wanted:
            Q[self.keys[k] + 1 : self.keys[k + 1]] = self._done[(k, a, b)][0]
        return Q, [self._done[w][1] for w in wanted]

    def _fill(self, todo: list[tuple[int, int, int]]) -> None:
        if not todo:
            return
        seeds, targets, owner = [], [], []
        for i, (k, a, b) in enumerate(todo):
            lo, hi = self.keys[k], self.keys[k + 1]
            t = (np.arange(lo + 1, hi) - lo)[:, None] / (hi - lo)
            seeds.append((1.0 - t) * self.layers[k][a] + t * self.layers[k + 1][b])
            targets.append(self.poses[lo + 1 : hi])
            owner += [i] * (hi - lo - 1)
        owner_ = np.array(owner, dtype=np.intp)
        if owner_.size:
            Q, hit = converge(
                self.chain, self.lower, self.upper, np.vstack(targets), np.vstack(seeds), self.tol
            )
            clear = (
                _smallest(self.clear, Q, self.keep) >= self.keep
                if self.clear is not None
                else np.ones(len(Q), dtype=bool)
            )
        for i, (k, a, b) in enumerate(todo):
            mine = owner_ == i
            inner = Q[mine] if mine.any() else np.zeros((0, len(self.lower)))
            run = np.vstack([self.layers[k][a][None], inner, self.layers[k + 1][b][None]])
            steps = (np.abs(np.diff(run, axis=0)) / self.step).max() <= 1.0
            sound = bool(steps and (not mine.any() or (hit[mine].all() and clear[mine].all())))
            self._done[(k, a, b)] = (inner, sound)


def _grown(edge: NDArray, a: NDArray, b: NDArray, bound: NDArray) -> NDArray:
    """An interval's edge costs with rows and columns for the nodes added since (their extra
    costs 0)."""
    if edge.shape == (len(a), len(b)):
        return edge
    out = edge_costs(a, b, bound)
    out[: edge.shape[0], : edge.shape[1]] = edge
    return out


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


def _smallest(clear: BatchClearance, Q: NDArray, keep: float) -> NDArray:
    c = clear.clearances(Q, keep + 0.05)
    return np.minimum(c.obstacle, c.self)
