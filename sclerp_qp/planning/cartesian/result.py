"""What :func:`~sclerp_qp.plan_path` returns: the rows of a whole Cartesian path and an honest
account of every waypoint."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from ..result import LimitViolation, PlanResult, Status


class FailureReason(str, Enum):
    """Why a waypoint of a path fails.

    Attributes:
        START: The screw move from the given ``q_start`` to the first waypoint failed.
        UNREACHABLE: No configuration inside the limits was found that reaches the waypoint.
        COLLIDES: Every configuration found that reaches the waypoint comes within the clearance
            of an obstacle (or of the arm's own links).
        RECONFIGURATION: No move from the previous waypoint within ``max_waypoint_step`` was
            found: the arm must reconfigure (the failure gives the smallest move found).
        ROWS: The rows between the waypoint and the one before come within the clearance.
    """

    START = "start"
    UNREACHABLE = "unreachable"
    COLLIDES = "collides"
    RECONFIGURATION = "reconfiguration"
    ROWS = "rows"

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class PathFailure:
    """The first waypoint of a path that fails, and why.

    Attributes:
        waypoint: Its index in ``poses``.
        reason: Why (a :class:`FailureReason`).
        message: A sentence for the user.
        reconfiguration: For ``RECONFIGURATION``, the smallest largest-joint move found from a
            configuration of the previous waypoint to one of this waypoint (rad, or m for a
            prismatic joint), else None.
        joint: The joint that moves most in that move, else None.
    """

    waypoint: int
    reason: FailureReason
    message: str
    reconfiguration: float | None = None
    joint: str | None = None


@dataclass(frozen=True)
class PathResult:
    """A joint path through every waypoint of a Cartesian path, and how well it did.

    Every figure is recomputed from the rows ``q`` by forward kinematics (MuJoCo's) and by the
    clearance of the watched geom pairs; none is the planner's own claim.

    Attributes:
        q: (K, n) every row, from the start: ``q[0]`` is ``q_start`` when one was given, else
            the configuration chosen for the first waypoint.
        poses: (K, 4, 4) the end-effector poses ``T_world_ee`` of the rows.
        waypoints: (N, 4, 4) the requested waypoint poses.
        waypoint_index: (N,) increasing: ``q[waypoint_index[i]]`` is waypoint i's configuration.
        status: How it ended: ``REACHED`` (every waypoint within the tolerances and every
            constraint kept), ``DEVIATION_EXCEEDED`` (that, but a row between waypoints leaves its
            segment by more than ``max_deviation``), ``UNREACHABLE``, ``BLOCKED`` (obstacles),
            ``STUCK`` (a reconfiguration beyond ``max_waypoint_step`` is needed), or the start
            move's status.
        success: True only if ``status`` is ``REACHED``: every waypoint within the tolerances,
            every waypoint step within ``max_waypoint_step``, every row inside the limits, no
            joint moving more than ``max_step`` between rows and every row clear.
        message: A sentence for the user: what happened and, where it failed, why.
        position_errors: (N,) each waypoint's position error (m).
        orientation_errors: (N,) each waypoint's orientation error (rad).
        waypoint_steps: (N - 1,) the largest change of a revolute joint between consecutive
            waypoints' configurations (rad; CppFlow's mjac per step).
        prismatic_steps: (N - 1,) the same for prismatic joints (m; 0 without any).
        max_waypoint_step: The bound on ``waypoint_steps`` (rad).
        max_joint_step: The largest change of any joint between consecutive rows (rad or m).
        max_limit_violation: The largest excursion of a row outside the limits (0.0 if none).
        violations: One entry per joint that leaves its limits.
        max_deviation_position: The largest distance of a row between two waypoints from its
            target on their ScLERP segment (m; 0.0 without such rows).
        max_deviation_orientation: The same for the orientation (rad).
        min_clearance: The smallest robot-obstacle distance over the rows (m), or None without
            obstacles (distances of the geoms' segments and boxes, equal to MuJoCo's
            ``mj_geomDistance`` where apart).
        closest_pair: The two geoms of ``min_clearance``, or None.
        min_self_clearance: The smallest distance between watched links of the arm (m), or None
            for an arm without such pairs (self-collision is always watched: the links keep
            ``clearance`` apart with obstacles, and apart without).
        closest_self_pair: The two geoms of ``min_self_clearance``, or None.
        clearance: The distance the path keeps (m): the given clearance with obstacles, 0
            (the links apart) without.
        failure: The first failing waypoint and why, or None.
        start: The screw move from the given ``q_start`` to the first waypoint (a
            :class:`~sclerp_qp.PlanResult`), or None for the free start (or when ``q_start``
            is on the first waypoint already).
        seconds: Wall-clock time of the plan.
    """

    q: NDArray[np.float64]
    poses: NDArray[np.float64]
    waypoints: NDArray[np.float64]
    waypoint_index: NDArray[np.intp]
    status: Status
    success: bool
    message: str
    position_errors: NDArray[np.float64]
    orientation_errors: NDArray[np.float64]
    waypoint_steps: NDArray[np.float64]
    prismatic_steps: NDArray[np.float64]
    max_waypoint_step: float
    max_joint_step: float
    max_limit_violation: float
    violations: tuple[LimitViolation, ...]
    max_deviation_position: float
    max_deviation_orientation: float
    min_clearance: float | None
    closest_pair: tuple[str, str] | None
    min_self_clearance: float | None
    closest_self_pair: tuple[str, str] | None
    clearance: float
    failure: PathFailure | None
    start: PlanResult | None
    seconds: float

    @property
    def q_start(self) -> NDArray[np.float64]:
        """The first row."""
        return self.q[0]

    @property
    def q_final(self) -> NDArray[np.float64]:
        """The last row (the last waypoint's configuration)."""
        return self.q[-1]

    @property
    def rows(self) -> int:
        """The number of rows K."""
        return int(self.q.shape[0])

    @property
    def waypoint_q(self) -> NDArray[np.float64]:
        """(N, n) the waypoints' configurations, ``q[waypoint_index]``."""
        return self.q[self.waypoint_index]

    @property
    def max_position_error(self) -> float:
        """The largest waypoint position error (m)."""
        return float(self.position_errors.max())

    @property
    def max_orientation_error(self) -> float:
        """The largest waypoint orientation error (rad)."""
        return float(self.orientation_errors.max())

    @property
    def mjac(self) -> float:
        """The largest revolute joint change between consecutive waypoints (rad)."""
        return float(self.waypoint_steps.max(initial=0.0))
