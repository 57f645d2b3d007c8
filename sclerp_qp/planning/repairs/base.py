"""The repair interface: one class a repair, chosen and ordered by ``PlanOptions.repairs``.

When the limits block the screw, the planner builds one :class:`RepairProblem` (the blocked
attempt and the goal configurations a multi-start IK found inside the limits) and hands it to
the repairs; each returns a :class:`Candidate` path or None, and :func:`~.select.select` keeps
the reached candidate closest to the screw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from ...ik.multistart import IkSolution
from ...robot.kinematic import Kinematic
from ...robot.poe import batch_kinematics
from ..context import PlanContext
from ..evaluate import combined_screw_deviation, screw_deviation
from ..result import Repair
from ..tracker import Track


class Candidate(NamedTuple):
    """A repaired path.

    Attributes:
        rows: The joint rows, ``rows[0] = q_start``.
        repair: The repair that made it.
        iterations: QP solves spent.
        reached: True if the repair's own rows reach ``T_goal`` (the planner checks it by FK).
        note: What the repair wants the user to know, or "".
        deviation: Its largest combined distance from the screw (m-eq: position + 0.1 m/rad
            orientation at each row's nearest point of the screw), by FK; NaN until
            :meth:`measured`.
        position: Its largest position distance from the screw (m), by FK; NaN until measured.
        orientation: Its largest orientation distance from the screw (rad); NaN until measured.
    """

    rows: list[NDArray]
    repair: Repair
    iterations: int
    reached: bool
    note: str = ""
    deviation: float = math.nan
    position: float = math.nan
    orientation: float = math.nan

    @classmethod
    def of(cls, track: Track, repair: Repair) -> Candidate:
        """The candidate of a tracking attempt."""
        return cls(track.rows, repair, track.iterations, track.done)

    def measured(self, robot: Kinematic, T_start: NDArray, T_goal: NDArray) -> Candidate:
        """This candidate with its deviations from the screw ``T_start -> T_goal``."""
        poses = batch_kinematics(robot, np.array(self.rows))[0]
        position, orientation = screw_deviation(poses, T_start, T_goal)
        return self._replace(
            deviation=combined_screw_deviation(poses, T_start, T_goal),
            position=position,
            orientation=orientation,
        )


@dataclass(frozen=True)
class RepairProblem:
    """What every repair of one blocked plan sees; no repair changes it.

    Attributes:
        ctx: The plan's robot, options, bounds and row QP.
        q_start: The start configuration.
        T_start: ``T_world_ee`` at ``q_start``.
        T_goal: The goal pose ``T_world_ee``.
        blocked: The first tracking attempt, which stopped where the screw is blocked.
        goals: Goal configurations inside the limits (and the extra constraints), nearest to
            ``q_start`` first (max-norm).
        reached: For a repair that ``refines``: the reached, measured candidates of every other
            repair (it runs after them, whatever the order of ``PlanOptions.repairs``); empty for
            the others.
    """

    ctx: PlanContext
    q_start: NDArray
    T_start: NDArray
    T_goal: NDArray
    blocked: Track
    goals: list[IkSolution]
    reached: tuple[Candidate, ...] = ()

    @property
    def reached_deviation(self) -> float:
        """The least :attr:`Candidate.deviation` among :attr:`reached` (inf if none)."""
        return min((c.deviation for c in self.reached), default=math.inf)


class RepairStrategy(Protocol):
    """One repair: a class with its :class:`Repair` kind, its role and a ``run`` method.

    Attributes:
        kind: The repair's name.
        fallback: True if it runs only when no other repair reached the goal.
        refines: True if it starts from the other repairs' reached candidates
            (:attr:`RepairProblem.reached`): it runs after every repair that does not.
    """

    kind: ClassVar[Repair]
    fallback: ClassVar[bool]
    refines: ClassVar[bool]

    def run(self, problem: RepairProblem) -> Candidate | None:
        """A repaired path for ``problem``, or None when this repair does not apply."""
        ...
