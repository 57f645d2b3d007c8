"""The key waypoints of a Cartesian path and their IK solutions, the layers of the search's graph.

Keys are at most ``most`` waypoints apart, and few enough that the hand moves at most
:data:`KEY_TRANSLATION` and turns at most :data:`KEY_ROTATION` between keys. Their solutions
come from the batched IK of the first, the last and every :data:`HUB_EVERY`-th key from random
starts, spread along their self-motions (:func:`~.waypoint_ik.walked_solutions`) and carried
along the keys (:func:`~.waypoint_ik.propagate`); :func:`densify` walks the self-motions of some
keys' solutions further where the search needs more to choose from.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ...geometry.so3 import rotation_angle
from ...robot.kinematic import Kinematic
from ...robot.poe import PoeChain
from .waypoint_ik import distinct, propagate, self_motion, walked_solutions

if TYPE_CHECKING:
    from .search import SearchSettings

KEY_TRANSLATION, KEY_ROTATION = 0.04, 0.35
"""Keys are at most this far apart along the path (m, rad of the hand's turn)."""

HUB_EVERY = 4
"""Every this many keys, a hub: its own random IK, self-motions walked and carried around."""

DENSIFY_SEEDS = 8
"""Solutions a key whose self-motions :func:`densify` walks."""

DENSIFY_WALK = 2
"""A densifying walk is this many times as long as the first walks."""

RECONFIGURATION_COST = 1e3
"""Nodes at or above this cost (unreached, barred) seed no densifying walk."""


def key_every(poses: NDArray, most: int) -> int:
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


def spread(layer: NDArray, count: int) -> NDArray:
    """The indices of up to ``count`` configurations of ``layer`` spread over its first
    joint's range."""
    order = np.argsort(layer[:, 0])
    pick = np.linspace(0, len(layer) - 1, min(count, len(layer))).round().astype(int)
    return order[pick]


def densify(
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
        seeds.append(layer[spread(layer, DENSIFY_SEEDS)] if len(layer) else layer)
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


def key_layers(
    robot: Kinematic,
    chain: PoeChain,
    poses: NDArray,
    settings: SearchSettings,
    rng: np.random.Generator,
    q_first: NDArray | None,
) -> list[NDArray]:
    """Solutions of the key poses (all at once): the IK solutions of the first and last poses
    and of every :data:`HUB_EVERY`-th key (a hub) from random starts, spread along their
    self-motions; the first's carried forward and the last's backward along every key, each
    hub's to the keys half-way to the next hub on either side (the middle of a path gets
    configurations its ends' tracks do not pass through: it may have to swing the elbow over an
    obstacle there). The distinct ones are kept. ``q_first`` is carried with the first's and is
    the first key's only solution."""
    lower, upper = np.asarray(robot.lower, float), np.asarray(robot.upper, float)
    n, tol, K = len(lower), settings.tolerances, len(poses)
    hubs = list(range(HUB_EVERY // 2, K - 1, HUB_EVERY))
    seeded = [0, K - 1, *hubs]
    starts = rng.uniform(lower, upper, (len(seeded), settings.starts, n))
    found = walked_solutions(
        robot, chain, poses[seeded], starts, tol, settings.spacing, settings.walk
    )
    first, last = found[0], found[1]
    if q_first is not None:  # the given start first, the others only carried along
        first = np.vstack([np.asarray(q_first, float)[None], first])
    reach = HUB_EVERY // 2
    runs = [(poses, first), (poses[::-1], last)]
    where = [(0, 1), (K - 1, -1)]
    for h, q in zip(hubs, found[2:], strict=True):
        runs += [
            (poses[h : min(h + reach, K - 1) + 1], q),
            (poses[max(h - reach, 0) : h + 1][::-1], q),
        ]
        where += [(h, 1), (h, -1)]
    layers: list[list[NDArray]] = [[] for _ in range(K)]
    for (origin, sign), carried in zip(
        where, propagate(chain, lower, upper, runs, tol), strict=True
    ):
        for step, q in enumerate(carried):
            layers[origin + sign * step].append(q)
    out = [np.vstack(parts) if parts else np.zeros((0, n)) for parts in layers]
    out = [q[distinct(q, settings.cell)] for q in out]
    if q_first is not None:
        out[0] = np.asarray(q_first, float)[None]
    return out
