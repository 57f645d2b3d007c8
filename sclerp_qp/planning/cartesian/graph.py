"""The layered graph of a Cartesian path and its shortest path.

Layer ``i`` holds candidate configurations of waypoint ``i`` (a key waypoint's solutions). An
edge joins every node of layer ``i`` to every node of layer ``i + 1``; it costs the joint motion
``sum_j |Δq_j|`` (rad or m) if every joint stays within its waypoint step (``|Δq_j| <= step_j``,
CppFlow's mjac), and :data:`RECONFIGURATION` more, plus the step's size, if not: such an edge is a
reconfiguration, which a path takes only where no layer-to-layer move within the steps exists.
A node costs what makes it a bad waypoint configuration (:func:`node_costs`: a pose not reached,
a watched pair closer than the clearance). Dynamic programming over the layers gives the path
of least cost from any node of the first layer (the free start), a node of infinite cost
excluded. Layers may be waypoints some apart (key waypoints): each interval has its own bound.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

RECONFIGURATION = 1e3
"""The cost of an edge that breaks a waypoint step (rad-equivalent), beyond its motion."""

UNREACHED = 1e6
"""The cost of a node that does not reach its waypoint's pose."""

PENETRATION = 1e5
"""The cost of a node a metre inside its clearance (rad-equivalent a metre)."""


class LayeredPath(NamedTuple):
    """The least-cost path through the layers.

    Attributes:
        nodes: (N,) the chosen node of each layer.
        cost: Its total cost.
        reconfigurations: The layers ``i`` whose edge to ``i + 1`` breaks a waypoint step.
    """

    nodes: NDArray
    cost: float
    reconfigurations: tuple[int, ...]


def node_costs(reached: NDArray, clearance: NDArray, keep: float) -> NDArray:
    """Each node's cost: :data:`UNREACHED` if its pose is not reached, plus :data:`PENETRATION`
    times how far (m) its smallest watched distance lies below ``keep``."""
    return np.where(reached, 0.0, UNREACHED) + PENETRATION * np.maximum(keep - clearance, 0.0)


def step_ratios(a: NDArray, b: NDArray, step: NDArray) -> NDArray:
    """(A, B) the largest ``|b_j - a_j| / step_j`` of every pair of configurations."""
    return (np.abs(b[None, :, :] - a[:, None, :]) / step).max(axis=2)


def edge_costs(a: NDArray, b: NDArray, bound: NDArray) -> NDArray:
    """(A, B) the cost of every edge from the configurations ``a`` (A, n) of one layer to ``b``
    (B, n) of the next: the joint motion, plus :data:`RECONFIGURATION` and the step's size
    (``max_j |Δq_j| / bound_j``) where a joint moves more than ``bound``."""
    motion = np.zeros((len(a), len(b)))
    ratio = np.zeros((len(a), len(b)))
    for j in range(a.shape[1]):  # a joint at a time: (A, B) arrays, not (A, B, n)
        move = np.abs(b[None, :, j] - a[:, None, j])
        motion += move
        np.maximum(ratio, move / bound[j], out=ratio)
    return motion + np.where(ratio <= 1.0, 0.0, RECONFIGURATION + ratio)


def shortest_path(costs: list[NDArray], edges: list[NDArray]) -> LayeredPath:
    """The least-cost path through the layers.

    Args:
        costs: Each layer's node costs (S_i,); a first-layer node of infinite cost is no start.
        edges: Each interval's edge costs (S_i, S_{i+1}) (:func:`edge_costs`, plus any extra).

    Returns:
        The path (with every path infinite, the nodes of the least-cost infinite one).
    """
    total = np.asarray(costs[0], dtype=float).copy()
    back = []
    for i, edge in enumerate(edges):
        through = total[:, None] + edge
        best = np.argmin(through, axis=0)
        total = through[best, np.arange(edge.shape[1])] + costs[i + 1]
        back.append(best)
    end = int(np.argmin(total))
    nodes = np.zeros(len(costs), dtype=np.intp)
    nodes[-1] = end
    for i in range(len(edges) - 1, -1, -1):
        nodes[i] = back[i][nodes[i + 1]]
    jumps = tuple(
        i for i, edge in enumerate(edges) if edge[nodes[i], nodes[i + 1]] >= RECONFIGURATION
    )
    return LayeredPath(nodes, float(total[end]), jumps)
