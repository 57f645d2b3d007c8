"""The benchmarks' random cases: per bundled arm and fixed seeds, a start and a goal pose.

``q_start`` is uniform inside the limits with :data:`MARGIN` margins, and the goal is
``T_goal = FK(q_other)``, where ``q_other`` is

- ``global``: another configuration drawn like ``q_start``;
- ``local``: ``clip(q_start + u)`` into the limits, ``u`` uniform in [-:data:`LOCAL_OFFSET`,
  :data:`LOCAL_OFFSET`] per joint (rad, or m for a prismatic joint): the everyday short move.

Every case is drawn from its own stream, so the first k cases are the same whatever the count.
"""

from __future__ import annotations

import zlib
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...robot.robot import Robot

SETS = ("global", "local")
"""The case sets: a goal anywhere in the workspace, or a short move."""

SEED = 2024
"""Root seed of every case stream."""

MARGIN = 0.05
"""Margin inside the limits for random configurations, as a fraction of each joint's range."""

LOCAL_OFFSET = 0.5
"""Half-width of the uniform joint offset of a ``local`` goal (rad or m)."""


class Case(NamedTuple):
    """One benchmark case.

    Attributes:
        arm: The bundled arm's name.
        set: ``"global"`` or ``"local"``.
        index: The case's number within its arm and set.
        q_start: The start configuration.
        q_goal: The configuration whose end-effector pose is the goal.
        T_goal: ``FK(q_goal)``, the goal pose ``T_world_ee``.
    """

    arm: str
    set: str
    index: int
    q_start: NDArray[np.float64]
    q_goal: NDArray[np.float64]
    T_goal: NDArray[np.float64]


def make_cases(robot: Robot, arm: str, case_set: str, count: int) -> list[Case]:
    """The first ``count`` cases of ``arm`` and ``case_set`` (see the module docstring)."""
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    margin = MARGIN * (hi - lo)
    stream = (SEED, zlib.crc32(arm.encode()), SETS.index(case_set))
    cases = []
    for i in range(count):
        rng = np.random.default_rng((*stream, i))
        q_start = rng.uniform(lo + margin, hi - margin)
        if case_set == "global":
            q_goal = rng.uniform(lo + margin, hi - margin)
        else:
            q_goal = np.clip(q_start + rng.uniform(-LOCAL_OFFSET, LOCAL_OFFSET, robot.n), lo, hi)
        cases.append(Case(arm, case_set, i, q_start, q_goal, robot.fk(q_goal)))
    return cases
