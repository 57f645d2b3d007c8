"""The stock mink loop: the baseline the ``qp`` planner is measured against.

What a mink user writes without this package: a :class:`mink.FrameTask` on the end-effector site,
the ScLERP poses ``T(tau_k) = sclerp(T_start, T_goal, k / targets)``, k = 1..targets, as its
targets one after another, then ``settle`` more steps at ``T_goal``; one :func:`mink.solve_ik`
and one ``integrate_inplace`` per target, with :class:`mink.ConfigurationLimit` as a hard
constraint and no repair of any kind. A QP that has no solution ends the loop early.

:func:`stock_mink_waypoints` is the same loop over the waypoints of a Cartesian path: one solve a
waypoint, then up to ``settle`` more at the same waypoint while it is not within the tolerances.

Every row also obeys the ``qp`` planner's per-row step bound: :class:`mink.VelocityLimit` with the
robot's speeds ``v_i`` and ``dt = max_step / max(v)`` bounds joint i's displacement per step by
``max_step * v_i / max(v)``, exactly the planner's box. (ConfigurationLimit bounds the displacement
by 0.95 of the distance left to a limit, whatever ``dt``.) Joints of the model that are not the
robot's (a door hinge, say) are frozen by an equality constraint.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import mink
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...geometry.screw import ScrewMotion
from ...robot.robot import Robot

TARGETS = 100
"""ScLERP targets of the stock loop, evenly spaced in tau."""

SETTLE = 100
"""Steps at the goal after the last ScLERP target."""

MAX_STEP = 0.1
"""The largest displacement of the fastest joint per step (rad or m), as the planner's default."""

DAMPING = 1e-6
"""Levenberg-Marquardt damping of every solve."""


class _Loop:
    """The stock loop's mink objects: a configuration at ``q0``, the FrameTask on the
    end-effector site, ConfigurationLimit (and the per-row VelocityLimit), the scene's joints
    frozen; :meth:`step` is one ``solve_ik`` toward a pose and its integration."""

    def __init__(
        self,
        robot: Robot,
        q0: NDArray,
        velocity_limit: bool,
        dt: float,
        solver: str,
        damping: float,
    ) -> None:
        model = robot.model
        self.robot, self.dt, self.solver, self.damping = robot, dt, solver, damping
        self.configuration = mink.Configuration(model)
        qpos = model.qpos0.copy()
        qpos[robot.qpos_adr] = q0
        self.configuration.update(qpos)
        self.task = mink.FrameTask(robot.ee_site, "site", position_cost=1.0, orientation_cost=1.0)
        self.limits: list[mink.Limit] = [mink.ConfigurationLimit(model)]
        if velocity_limit:
            speeds = np.asarray(robot.velocity_limits, dtype=float).tolist()
            self.limits.append(
                mink.VelocityLimit(model, dict(zip(robot.names, speeds, strict=True)))
            )
        others = sorted(set(range(model.nv)) - {int(i) for i in robot.dof_adr})
        self.constraints = [mink.DofFreezingTask(model, others)] if others else []

    def step(self, T: NDArray) -> NDArray | None:
        """One solve toward the pose ``T`` and its integration: the robot's new joint values,
        or None if the QP had no solution."""
        self.task.set_target(mink.SE3.from_matrix(T))
        try:
            v = mink.solve_ik(
                self.configuration,
                [self.task],
                self.dt,
                solver=self.solver,
                damping=self.damping,
                limits=self.limits,
                constraints=self.constraints,
            )
        except mink.NoSolutionFound:
            return None
        self.configuration.integrate_inplace(v, self.dt)
        return self.configuration.q[self.robot.qpos_adr].copy()


class StockPath(NamedTuple):
    """The rows of one run of the stock loop.

    Attributes:
        q: (N, n) robot joint values after each step; ``q[0]`` is ``q_start``.
        seconds: Wall-clock time of the loop, setup included.
        solves: The ``solve_ik`` calls made.
        failed: True if a QP had no solution and the loop ended early.
        qpos: The model's full ``qpos`` after the last step (joints of the scene included).
    """

    q: NDArray[np.float64]
    seconds: float
    solves: int
    failed: bool
    qpos: NDArray[np.float64]


def stock_mink_path(
    robot: Robot,
    q_start: ArrayLike,
    T_goal: ArrayLike,
    *,
    solver: str = "daqp",
    targets: int = TARGETS,
    settle: int = SETTLE,
    max_step: float = MAX_STEP,
    velocity_limit: bool = True,
    damping: float = DAMPING,
) -> StockPath:
    """Run the stock mink loop from ``q_start`` toward ``T_goal`` (see the module docstring).

    Args:
        robot: The arm; the loop solves on ``robot.model`` with a fresh :class:`mink.Configuration`.
        q_start: The start configuration (n,).
        T_goal: The goal pose ``T_world_ee`` (4x4).
        solver: The qpsolvers backend of :func:`mink.solve_ik`.
        targets: ScLERP targets, tau = 1/targets ... 1.
        settle: Further steps with the target at ``T_goal``.
        max_step: The fastest joint's largest displacement per step (rad or m).
        velocity_limit: Whether to add the :class:`mink.VelocityLimit` that bounds each step.
        damping: Levenberg-Marquardt damping of each solve.

    Returns:
        The rows, one per step after ``q_start``, and the time taken.
    """
    t0 = time.perf_counter()
    q0 = robot.check_q(q_start, "q_start")
    dt = max_step / float(np.max(robot.velocity_limits))

    loop = _Loop(robot, q0, velocity_limit, dt, solver, damping)
    motion = ScrewMotion.between(robot.fk(q0), T_goal)
    taus = np.concatenate([np.arange(1, targets + 1) / targets, np.ones(settle)])
    rows = [q0.copy()]
    solves, failed = 0, False
    for T in motion.at(taus):
        solves += 1
        q = loop.step(T)
        if q is None:
            failed = True
            break
        rows.append(q)
    seconds = time.perf_counter() - t0
    return StockPath(np.array(rows), seconds, solves, failed, loop.configuration.q.copy())


SETTLE_PER_WAYPOINT = 3
"""Extra solves at a waypoint of :func:`stock_mink_waypoints` while it is not reached (the
first waypoint gets :data:`SETTLE`)."""


class StockWaypoints(NamedTuple):
    """One run of the stock loop over the waypoints of a path.

    Attributes:
        q: (K, n) robot joint values after each step; ``q[0]`` is ``q_start``.
        waypoint_index: (N,) the row that ends each waypoint's solves (its configuration), or
            fewer entries when a QP had no solution.
        seconds: Wall-clock time of the loop, setup included.
        solves: The ``solve_ik`` calls made.
        failed: True if a QP had no solution and the loop ended early.
    """

    q: NDArray[np.float64]
    waypoint_index: NDArray[np.intp]
    seconds: float
    solves: int
    failed: bool


def stock_mink_waypoints(
    robot: Robot,
    q_start: ArrayLike,
    poses: ArrayLike,
    *,
    solver: str = "daqp",
    settle: int = SETTLE_PER_WAYPOINT,
    approach: int = SETTLE,
    max_step: float = MAX_STEP,
    position_tolerance: float = 1e-4,
    orientation_tolerance: float = 1e-3,
    damping: float = DAMPING,
) -> StockWaypoints:
    """Track the waypoints ``poses`` (N, 4, 4) from ``q_start`` with the stock loop.

    For each waypoint: one :func:`mink.solve_ik` toward it (FrameTask, ConfigurationLimit and
    the per-row VelocityLimit as hard constraints, no obstacles), then up to ``settle`` more while
    the waypoint is not within the tolerances (by MuJoCo's FK); the first waypoint gets up to
    ``approach`` (from a ``q_start`` away from it). No repair, no collision rows.

    Returns:
        The rows, the row of each waypoint, and the time taken.
    """
    t0 = time.perf_counter()
    q0 = robot.check_q(q_start, "q_start")
    dt = max_step / float(np.max(robot.velocity_limits))
    loop = _Loop(robot, q0, True, dt, solver, damping)
    rows, index = [q0.copy()], []
    solves, failed = 0, False
    for i, T in enumerate(np.asarray(poses, dtype=float)):
        extra = approach if i == 0 else settle
        for k in range(extra + 1):
            solves += 1
            q = loop.step(T)
            if q is None:
                failed = True
                break
            rows.append(q)
            T_q = robot.fk(q)
            dp = float(np.linalg.norm(T_q[:3, 3] - T[:3, 3]))
            dR = T_q[:3, :3].T @ T[:3, :3]
            angle = float(np.arccos(np.clip(0.5 * (np.trace(dR) - 1.0), -1.0, 1.0)))
            if k < extra and dp <= position_tolerance and angle <= orientation_tolerance:
                break
        if failed:
            break
        index.append(len(rows) - 1)
    seconds = time.perf_counter() - t0
    return StockWaypoints(np.array(rows), np.array(index, dtype=np.intp), seconds, solves, failed)
