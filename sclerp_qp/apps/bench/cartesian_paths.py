"""The Cartesian paths of ``bench cartesian`` on the bundled arms: shapes in the hand's frame.

Each shape is a list of points in the hand frame of its first waypoint (metres), the hand's
orientation held: a line, a circle, a square with sharp corners, a helix, a figure-eight and a
flappy-bird-like zig-zag (up and down across a line). A placement puts the first waypoint at the
pose ``FK(q_c)`` of a configuration ``q_c`` drawn inside the limits (10% margins) from a fixed
seed, so ``q_c`` reaches the first waypoint; whether the rest is reachable is what a witness
shows (:mod:`.cartesian`).
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Callable, Mapping
from itertools import pairwise
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

SPACING = 0.004
"""About this far (m) between consecutive waypoints."""

SIZE = 0.08
"""The shapes' size (m): a line's length is twice it, a circle's radius half of it."""


def _resampled(points: NDArray) -> NDArray:
    """The polyline ``points`` (M, 3) resampled at about :data:`SPACING`, corners kept."""
    out = [points[0]]
    for a, b in pairwise(points):
        k = max(1, math.ceil(np.linalg.norm(b - a) / SPACING))
        out += [a + (b - a) * (i / k) for i in range(1, k + 1)]
    return np.array(out)


def _curve(f: Callable[[NDArray], NDArray], length: float) -> NDArray:
    """A smooth curve ``f(t)``, t in [0, 1], sampled about :data:`SPACING` apart along it."""
    t = np.linspace(0.0, 1.0, max(2, math.ceil(length / SPACING) + 1))
    p = f(t)
    return p - p[0]


def line() -> NDArray:
    """A straight line ``2 SIZE`` along the hand's x axis."""
    return _resampled(np.array([[0.0, 0.0, 0.0], [2 * SIZE, 0.0, 0.0]]))


def circle() -> NDArray:
    """A circle of radius ``SIZE / 2`` in the hand's xy plane, starting on it."""
    r = SIZE / 2
    return _curve(
        lambda t: np.stack([r * np.cos(2 * np.pi * t), r * np.sin(2 * np.pi * t), 0 * t], axis=1),
        2 * np.pi * r,
    )


def square() -> NDArray:
    """A square of side ``SIZE`` in the hand's xy plane: four sharp corners."""
    s = SIZE
    corners = np.array([[0, 0, 0], [s, 0, 0], [s, s, 0], [0, s, 0], [0, 0, 0]], dtype=float)
    return _resampled(corners)


def helix() -> NDArray:
    """Two turns of radius ``SIZE / 3`` rising ``SIZE`` along the hand's z axis."""
    r, turns = SIZE / 3, 2
    return _curve(
        lambda t: np.stack(
            [
                r * np.cos(2 * np.pi * turns * t),
                r * np.sin(2 * np.pi * turns * t),
                SIZE * t,
            ],
            axis=1,
        ),
        math.hypot(2 * np.pi * r * turns, SIZE),
    )


def figure_eight() -> NDArray:
    """A figure-eight (a lemniscate of Gerono) ``SIZE`` wide in the hand's xy plane."""
    a = SIZE / 2
    return _curve(
        lambda t: np.stack(
            [a * np.sin(2 * np.pi * t), a * np.sin(2 * np.pi * t) * np.cos(2 * np.pi * t), 0 * t],
            axis=1,
        ),
        3.1 * SIZE,
    )


def zigzag() -> NDArray:
    """A flappy-bird-like zig-zag: ``2 SIZE`` along x, up and down ``SIZE / 2`` along y, five
    sharp turns."""
    x = np.linspace(0.0, 2 * SIZE, 7)
    y = np.where(np.arange(7) % 2 == 1, SIZE / 2, 0.0)
    return _resampled(np.stack([x, y, 0 * x], axis=1))


SHAPES: Mapping[str, Callable[[], NDArray]] = MappingProxyType(
    {
        "line": line,
        "circle": circle,
        "square": square,
        "helix": helix,
        "figure_eight": figure_eight,
        "zigzag": zigzag,
    }
)
"""Shape name -> its points in the first waypoint's hand frame."""


def placement(robot, arm: str, shape: str, index: int, seed: int) -> tuple[NDArray, NDArray]:
    """Placement ``index`` of ``shape`` on ``arm``: ``(q_c, poses)``, from its own stream.

    ``q_c`` is uniform inside the limits with 10% margins; the poses are ``T_c`` (``FK(q_c)``)
    moved by each point of the shape in ``T_c``'s frame, at ``T_c``'s orientation.
    """
    rng = np.random.default_rng((seed, zlib.crc32(f"{arm}/{shape}".encode()), index))
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    margin = 0.1 * (hi - lo)
    q_c = rng.uniform(lo + margin, hi - margin)
    T_c = robot.fk(q_c)
    points = SHAPES[shape]()
    poses = np.repeat(T_c[None], len(points), axis=0)
    poses[:, :3, 3] = T_c[:3, 3] + points @ T_c[:3, :3].T
    return q_c, poses
