"""Short moves pressed on the joint limits beside two boxes by the forearm (issue 22's detours).

A TORM-like segment: the start has one to three joints on their limits (as a previous segment
leaves them), the goal is ``FK(q_goal)`` a few millimetres away with ``q_goal = q_start + dq``
(the pressed joints move inward or stay), and two boxes stand beside the forearm: ``box_a`` on
the side the forearm moves to, its nearest face exactly ``clearance + safety margin`` (12 mm)
from the arm at the start, as a previous segment pressed against it would leave it; ``box_b`` on
the other side, 15 to 30 mm away. The joint line from ``q_start`` to ``q_goal`` is the *near
path*: inside the limits, on the screw to second order, and at least ``clearance`` + 0.2 mm from
both boxes on every row (a case where it is not is drawn again). So a path within a hair of the
screw exists that keeps the clearance; a planner that returns one far off the screw took a
detour it did not need.

Every case is drawn from a seeded generator, so the benchmark and the tests see the same ones.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...ik.collision import SAFETY_MARGIN, ObstacleAvoidance
from ...planning.evaluate import screw_deviation
from ...planning.joint_line import joint_line
from ...robot.obstacles import Box
from ...robot.robot import Robot

FOREARM = {
    "baxter": "w0_geom",
    "panda": "joint5_geom",
    "ur5e": "elbow_geom",
    "panda_capsules": "link5_capsule",
}
"""The forearm's geom on each arm the set runs on (``panda_capsules``: the Menagerie Panda with
jrl's capsules, ``scenes/panda_capsules.xml``)."""

CLEARANCE = 0.01
"""The clearance the cases are built for (m)."""

MOVE = (0.002, 0.008)
"""The hand's move (m), drawn uniformly."""

HALF_SIZES = (0.03, 0.06, 0.06)
"""The boxes' half sizes (m): thin along the direction they face the forearm."""

NEAR_GAP = (0.015, 0.03)
"""``box_b``'s distance from the arm at the start (m), drawn uniformly."""

LINE_SLACK = 2e-4
"""The near path keeps at least ``clearance`` + this (m) from both boxes."""

SEED = 22
"""The generator's seed (issue 22)."""


class ForearmCase(NamedTuple):
    """One case.

    Attributes:
        index: Its number among the arm's cases.
        pressed: How many joints start on a limit.
        q_start: The start, those joints on their limits.
        q_goal: The near path's end, ``T_goal = FK(q_goal)``.
        T_goal: The goal pose.
        boxes: ``box_a`` (at the kept distance, on the forearm's way) and ``box_b``.
        reference: The near path's deviation from the screw by FK, ``(m, rad)``.
        line_clearance: Its smallest distance from the boxes (m).
    """

    index: int
    pressed: int
    q_start: NDArray
    q_goal: NDArray
    T_goal: NDArray
    boxes: tuple[Box, Box]
    reference: tuple[float, float]
    line_clearance: float


def forearm_cases(robot: Robot, arm: str, count: int, seed: int = SEED) -> list[ForearmCase]:
    """``count`` cases for ``arm`` (a key of :data:`FOREARM`), drawn as the module says.

    Draws that fail a condition (a near path too close to a box, a hand that does not move) are
    drawn again, at most 100 times a case.
    """
    rng = np.random.default_rng(seed)
    out: list[ForearmCase] = []
    for _ in range(100 * count):
        if len(out) == count:
            break
        case = _draw(robot, FOREARM[arm], rng, len(out))
        if case is not None:
            out.append(case)
    return out


def _draw(robot: Robot, forearm: str, rng: np.random.Generator, index: int) -> ForearmCase | None:
    pressed = 1 + index % 3
    q0 = rng.uniform(robot.lower + 0.2, robot.upper - 0.2)
    joints = rng.choice(robot.n, pressed, replace=False)
    upper = rng.integers(0, 2, pressed).astype(bool)
    q0[joints] = np.where(upper, robot.upper[joints], robot.lower[joints])
    dq = rng.normal(size=robot.n)
    inward = np.where(upper, -np.abs(dq[joints]), np.abs(dq[joints]))
    dq[joints] = inward * (rng.random(pressed) < 0.5)  # pressed joints move inward or stay
    p0 = robot.fk(q0)[:3, 3]
    rate = np.linalg.norm(robot.fk(q0 + 1e-4 * dq)[:3, 3] - p0) / 1e-4
    if not 1e-6 < rate < np.inf:
        return None
    q1 = np.clip(q0 + dq * rng.uniform(*MOVE) / rate, robot.lower, robot.upper)
    if np.abs(q1 - q0).max() > 0.1:  # more than a row or two: not a short move
        return None
    probe = ObstacleAvoidance(robot, [], self_collision=False)
    g = probe.model.geom(forearm).id
    probe._set(q0)
    c0, axis = probe.data.geom_xpos[g].copy(), probe.data.geom_xmat[g].reshape(3, 3)[:, 2].copy()
    probe._set(q1)
    u = probe.data.geom_xpos[g] - c0
    u -= axis * (u @ axis)  # the forearm's sideways motion
    if np.linalg.norm(u) < 1e-7:
        return None
    u /= np.linalg.norm(u)
    keep = CLEARANCE + SAFETY_MARGIN
    box_a = _box_at_gap(robot, q0, c0, u, keep, "box_a")
    box_b = _box_at_gap(robot, q0, c0, -u, rng.uniform(*NEAR_GAP), "box_b")
    avoid = ObstacleAvoidance(robot, [box_a, box_b], CLEARANCE)
    line = np.array(joint_line(q0, q1, np.full(robot.n, 0.025)))
    clear = float(avoid.path_clearance(line).per_row.min())
    if clear < CLEARANCE + LINE_SLACK or avoid.sinking_row(line) is not None:
        return None
    T0, T1 = robot.fk(q0), robot.fk(q1)
    reference = screw_deviation(np.stack([robot.fk(q) for q in line]), T0, T1)
    return ForearmCase(index, pressed, q0, q1, T1, (box_a, box_b), reference, clear)


def _box_at_gap(
    robot: Robot, q: NDArray, centre: NDArray, u: NDArray, gap: float, name: str
) -> Box:
    """A box facing the forearm along ``u`` whose nearest face is ``gap`` from the arm at ``q``
    (bisection on its offset along ``u``; the box's x axis is ``u``)."""
    rotation = _frame(u)
    probe = ObstacleAvoidance(robot, [Box(centre, HALF_SIZES, rotation, name=name)], 0.0)
    geom = probe.model.geom(name).id
    near, far = 0.0, 0.5
    for _ in range(40):
        mid = 0.5 * (near + far)
        probe.model.geom_pos[geom] = centre + mid * u  # a static geom: moved in the model
        d = min(probe.distances(q)).distance
        near, far = (mid, far) if d < gap else (near, mid)
    return Box(centre + far * u, HALF_SIZES, rotation, name=name)


def _frame(x: NDArray) -> NDArray:
    """A rotation whose first column is the unit vector ``x``."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    y = np.cross(helper, x)
    y /= np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])
