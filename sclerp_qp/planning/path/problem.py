"""What a whole path must do, what the optimiser returns, and how hard it works.

:class:`PathProblem` is the problem (the screw, the bounds, the tolerances, extra rows),
:class:`OptimizedPath` the result of :func:`~sclerp_qp.planning.path.optimize.optimize_path`, and
:class:`OptimizerOptions` its validated options (the planner's path repair takes
``PlanOptions.path_optimizer``). Fewer candidates (``prescreen``, ``keep``) or iterations make a
repaired plan faster and, on some cases, farther from the screw.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..._checks import check_bool, check_int, check_positive, check_real
from ...errors import InvalidInputError
from ...geometry.screw import ScrewMotion
from ...geometry.se3 import ORIENTATION_WEIGHT, pose_error
from ...ik.pose_loop import RowBox, RowSolver, Tolerance
from ...ik.row_qp import RowQP
from ...robot.kinematic import Kinematic
from ...robot.poe import batch_kinematics
from ...robot.robot import Robot

RowConstraints = Callable[[NDArray, NDArray], "tuple[NDArray, NDArray] | None"]
"""``row_constraints(q, dq) -> (G, h) | None``: rows ``G dq' <= h`` on a displacement ``dq'`` from
``q``, for the displacement ``dq`` about to be taken or checked (a clearance row's safety margin
shrinks with its size, :func:`~sclerp_qp.ik.collision.margin_scale`)."""

TrackRows = Callable[[NDArray, NDArray, NDArray], Sequence[NDArray]]
"""``track_rows(q0, T_from, T_to) -> rows``: follow ``sclerp(T_from, T_to, tau)`` from ``q0``;
the rows (``rows[0] = q0``) end where the screw is blocked, or at ``T_to``."""


class PathProblem(NamedTuple):
    """What a path must do: follow ``motion`` to ``T_goal`` inside the bounds.

    Attributes:
        robot: The robot; ``robot.kinematics(q) -> (T_world_ee, J_s)``.
        motion: The screw motion from ``T_world_ee(q_start)`` to ``T_goal``.
        T_goal: The goal pose ``T_world_ee`` (4x4, base frame, metres).
        lower: Joint lower limits every row keeps (n,), e.g. a hair inside the robot's.
        upper: Joint upper limits (n,).
        step: The most joint i may move between two rows (n,), > 0.
        row: The row QP of the rows the optimiser adds or moves on its own (the goal's polish,
            the posture starts): the plan's, with the user's tasks and limits and its budget.
        position_tolerance: The last row reaches the goal within this (m).
        orientation_tolerance: And within this (rad).
        row_constraints: Extra rows ``G dq <= h`` on each row's displacement from the row before,
            evaluated there for that displacement (:data:`RowConstraints`), or None.
        orientation_weight: ``w`` of the optimised error ``c_k`` (m/rad): the reported measure's
            0.1 by default; :func:`~.optimize.tighten_position` lowers it.
    """

    robot: Kinematic
    motion: ScrewMotion
    T_goal: NDArray
    lower: NDArray
    upper: NDArray
    step: NDArray
    row: RowSolver
    position_tolerance: float = 1e-4
    orientation_tolerance: float = 1e-3
    row_constraints: RowConstraints | None = None
    orientation_weight: float = ORIENTATION_WEIGHT

    def poses(self, rows: NDArray) -> NDArray:
        """``T_world_ee`` of every row (N, 4, 4), by batched forward kinematics."""
        return batch_kinematics(self.robot, rows)[0]

    @property
    def tolerance(self) -> Tolerance:
        """The goal's position and orientation tolerances."""
        return Tolerance(self.position_tolerance, self.orientation_tolerance)

    def box(self, q: NDArray) -> RowBox:
        """The box of the row after ``q``: the limits intersected with the step around ``q``."""
        return RowBox.around(q, self.lower, self.upper, self.step)

    def reaches(self, q: NDArray) -> bool:
        """True if ``T_world_ee(q)`` is within both tolerances of ``T_goal``."""
        e = pose_error(self.robot.kinematics(q)[0], self.T_goal)
        return bool(
            np.linalg.norm(e[:3]) <= self.position_tolerance
            and np.linalg.norm(e[3:]) <= self.orientation_tolerance
        )


def path_problem(
    robot: Robot,
    q_start: ArrayLike,
    T_goal: ArrayLike,
    max_step: float = 0.1,
    position_tolerance: float = 1e-4,
    orientation_tolerance: float = 1e-3,
    row_constraints: RowConstraints | None = None,
) -> PathProblem:
    """The problem of the planner's bounds: limits ``1e-9 * range`` inside, ``step`` by speed.

    Joint i moves at most ``max_step * v_i / max(v)`` a row, ``v = robot.velocity_limits``; the
    row QP is the robot's own (:class:`~sclerp_qp.ik.row_qp.RowQP`, no user tasks or limits).

    Raises:
        InvalidInputError: If ``max_step`` or a tolerance is not a positive number.
    """
    for name, value in (
        ("max_step", max_step),
        ("position_tolerance", position_tolerance),
        ("orientation_tolerance", orientation_tolerance),
    ):
        if not (np.isfinite(value) and value > 0.0):
            raise InvalidInputError(f"{name} must be a positive number, got {value!r}")
    q0 = robot.check_q(q_start, "q_start")
    T_goal = np.asarray(T_goal, dtype=float)
    motion = ScrewMotion.between(robot.kinematics(q0)[0], T_goal)
    v = np.asarray(robot.velocity_limits, dtype=float)
    margin = 1e-9 * (robot.upper - robot.lower)
    return PathProblem(
        robot,
        motion,
        T_goal,
        robot.lower + margin,
        robot.upper - margin,
        max_step * v / v.max(),
        RowQP(robot),
        position_tolerance,
        orientation_tolerance,
        row_constraints,
    )


class OptimizedPath(NamedTuple):
    """An optimised path, every figure recomputed by forward kinematics from its rows.

    Attributes:
        rows: (N, n) joint path; ``rows[0]`` is ``q_start``; every row inside the limits and every
            step within the bound exactly, and the extra rows (if any) verified on every step.
        reached: The last row is within both tolerances of ``T_goal``.
        deviation: The largest combined deviation of a row from the screw path, position plus
            ``orientation_weight`` (the problem's; 0.1 m/rad unless lowered) times orientation at
            the jointly nearest path point (m-equivalent).
        deviation_position: The largest distance of a row's position from the screw path (m).
        deviation_orientation: The largest angle of a row's orientation from the path (rad).
        candidate: The index of the initial path it was optimised from.
        qp_solves: QP solves spent over all candidates.
        out_of_time: True if the deadline cut the optimisation short (the best path by then).
    """

    rows: NDArray
    reached: bool
    deviation: float
    deviation_position: float
    deviation_orientation: float
    candidate: int
    qp_solves: int
    out_of_time: bool = False


SOLVERS = ("auto", "piqp", "osqp")
"""The optimiser's QP backends: ``"auto"`` is PIQP when it is installed, else OSQP."""

MAX_WAYPOINTS = 1000
"""The most ``OptimizerOptions.waypoints``, ten times the default: every SQP iteration solves a
QP over all K rows (K x n variables), and a repaired move's time grows faster than K."""

MAX_SQP_ITERATIONS = 1000
"""The most ``screen_iterations`` and ``iterations`` of a candidate (with ``stall = 0`` every one
runs)."""


@dataclass(frozen=True)
class OptimizerOptions:
    """Knobs of the whole-path optimiser; the defaults are what was measured.

    Attributes:
        waypoints: The fewest rows K of a refined path (more when a candidate's joint travel needs
            them at 70% of the step bound), at most :data:`MAX_WAYPOINTS`.
        coarsening: Screening uses ``K / coarsening`` waypoints and ``coarsening`` times the step.
        prescreen: How many candidates, those with the smallest largest error as given, are
            screened.
        screen_iterations: SQP iterations of each candidate at the coarse resolution (at most
            :data:`MAX_SQP_ITERATIONS`, as ``iterations``).
        keep: How many of the best screened candidates are refined.
        iterations: SQP iterations of a refined candidate.
        trust_region: The initial trust-region radius on each joint (rad or m); tau gets half.
        mean_weight: Weight of the mean squared row error beside the largest one (the weight of
            ``|W e_k|^2`` is ``mean_weight / (K s)``, s the current largest error).
        smooth_weight: Weight of the squared second differences of the rows, times ``s``
            (m/rad^2 per metre of error), so that it stays small beside the deviation.
        goal_weight: Weight of the last row's squared pose error, over ``s``; the polish of
            :func:`~.optimize.optimize_path` closes what is left.
        stall: A candidate's SQP stops once two iterations have lowered its largest error by
            less than this fraction of it (0: run every iteration).
        solver: The QP backend, one of :data:`SOLVERS`: ``"auto"`` (PIQP if installed, else
            OSQP), ``"piqp"`` (OSQP if PIQP is missing or fails on a candidate) or ``"osqp"``.
        position_pass: The path repair's second pass where its path leaves the screw in position
            (:func:`~sclerp_qp.planning.path.optimize.tighten_position`): nearer in position at
            about the same combined deviation, for 25 to 50% more time on those cases (measured).
    """

    waypoints: int = 100
    coarsening: int = 4
    prescreen: int = 6
    screen_iterations: int = 6
    keep: int = 2
    iterations: int = 15
    trust_region: float = 0.3
    mean_weight: float = 0.3
    smooth_weight: float = 0.1
    goal_weight: float = 100.0
    stall: float = 0.005
    solver: str = "auto"
    position_pass: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.solver, str) or self.solver not in SOLVERS:
            raise InvalidInputError(f"solver must be one of {SOLVERS}, got {self.solver!r}")
        check_int(self.waypoints, "waypoints", minimum=1, maximum=MAX_WAYPOINTS)
        for name in ("coarsening", "prescreen", "keep"):
            check_int(getattr(self, name), name, minimum=1)
        check_bool(self.position_pass, "position_pass")
        for name in ("screen_iterations", "iterations"):
            check_int(getattr(self, name), name, minimum=0, maximum=MAX_SQP_ITERATIONS)
        if check_real(self.stall, "stall") < 0.0:
            raise InvalidInputError(f"stall must be a number >= 0, got {self.stall!r}")
        for name in ("trust_region", "mean_weight", "smooth_weight", "goal_weight"):
            check_positive(getattr(self, name), name)
