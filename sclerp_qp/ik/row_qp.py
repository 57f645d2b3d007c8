r"""The row QP of the planner, built from mink's tasks and limits.

One row moves the robot from ``q`` by the joint displacement ``dq`` that solves mink's
differential-IK QP (``mink.solve_ik`` with ``dt = 1``: a row is one time unit, so mink's velocity
``v`` *is* the row's displacement and ``mink.VelocityLimit(model, {"e1": 0.01})`` means at most
0.01 rad a row):

.. math::

    \min_{dq}\; \tfrac12 dq^T H dq + c^T dq \quad \text{s.t.} \quad lo \le dq \le hi,\;
    G dq \le h,

where ``(H, c)`` sums the tasks' ``compute_qp_objective`` and ``(G, h)`` stacks the limits'
``compute_qp_inequalities(configuration, dt=1)``. The default problem is mink's own objects:

- ``FrameTask`` on the end-effector site, target ``T_target`` (the pose on the screw), with
  ``position_cost = weights.position`` and ``orientation_cost = weights.orientation``;
- ``DampingTask`` with cost ``sqrt(weights.damping)``;
- ``PostureTask`` with target ``q + posture`` and cost ``sqrt(weights.posture)``, only when a
  posture reference is given;
- the box ``[lo, hi]``: the planner's ``ConfigurationLimit`` (gain 1, its limits a hair inside
  the joint range) intersected with its ``VelocityLimit`` (the per-row step), which mink would
  write as the rows ``[I; -I] dq <= [hi; -lo]``; here they are the QP's simple bounds.

mink's task costs multiply the residual, so ``QpWeights`` keeps its meaning: the objective is
``½|W(J dq + e)|² + ½ λ|dq|² + ½ w_p|dq - posture|²`` with ``W = diag(w_pos I, w_ori I)`` and
mink's frame error, the body-frame right-minus ``log(T_world_ee^-1 T_target)`` with its exact
Jacobian (see :mod:`~sclerp_qp.ik.fast_row`). It is the planner's only row step: the tracker, the
repairs, the goal IK and the path optimiser's polish all solve it.

Paths: without user tasks the objective is assembled by hand
(:class:`~sclerp_qp.ik.fast_row.FastRowObjective`, the same numbers as mink's tasks), and
without user limits the QP goes to DAQP directly. User tasks and limits are always evaluated by
mink (``compute_qp_objective``, ``compute_qp_inequalities``), their numbers added to the QP.

Frozen joints: a model may hold joints that are not the robot's (a door hinge of the scene).
Those stay at ``model.qpos0`` and their velocities are 0: the QP has the robot's ``n`` dofs
only, taking the robot's block of every task's ``H``, ``c`` and the robot's columns of every
limit's ``G``.
"""

from __future__ import annotations

from collections.abc import Sequence

import daqp
import mink
import mujoco
import numpy as np
from mink.tasks import BaseTask
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidInputError
from ..robot.robot import Robot
from .collision_limit import CollisionLimit
from .fast_row import FastRowObjective, wxyz_xyz
from .solvers import c_float, check_solver, solve_box_qp
from .user_objects import check_user_objects
from .weights import QpWeights

DT = 1.0
"""The time step every mink call gets: one row is one time unit."""


class RowQP:
    """The differential-IK QP of one row, from mink's tasks and limits (module docstring).

    Built once per plan and called once per QP solve. It works in the calling thread's
    ``mink.Configuration`` of the robot (:meth:`Robot.configuration`): build one per thread.

    Attributes:
        robot: The robot.
        weights: The default QP weights.
        solver: The qpsolvers backend (``"daqp"`` is called directly).
        tasks: The user's extra mink tasks (built on ``robot.model``).
        limits: The user's extra mink limits (and :class:`CollisionLimit`).
        configuration: The ``mink.Configuration`` of ``robot.model`` the tasks and limits see
            (``robot.configuration()``); during a solve it holds the solve's ``q``.
        fast: Whether the default tasks use the hand-assembled objective (else mink's objects).
    """

    def __init__(
        self,
        robot: Robot,
        weights: QpWeights | None = None,
        solver: str = "daqp",
        tasks: Sequence[BaseTask] = (),
        limits: Sequence[mink.Limit] = (),
        *,
        fast: bool = True,
    ) -> None:
        """Build the tasks and the configuration.

        Args:
            robot: The robot (a MuJoCo model with an end-effector site).
            weights: The QP weights (default :class:`QpWeights`).
            solver: A qpsolvers backend name.
            tasks: Extra mink tasks, on ``robot.model``; each owns its target.
            limits: Extra mink limits, on ``robot.model``, e.g. ``mink.VelocityLimit(
                robot.model, {"e1": 0.01})`` (0.01 rad a row) or a :class:`CollisionLimit`.
            fast: False evaluates the default tasks through mink's ``FrameTask``,
                ``DampingTask`` and ``PostureTask`` objects too (slower, the same numbers).

        Raises:
            InvalidInputError: A robot that is not a :class:`~sclerp_qp.Robot`, bad weights, a
                task or limit that is not a mink one, or one that does not fit the robot's model
                (:func:`~sclerp_qp.ik.user_objects.check_user_objects`).
            UnknownChoiceError: A solver qpsolvers does not have.
        """
        if not isinstance(robot, Robot):
            raise InvalidInputError(
                f"RowQP needs a sclerp_qp.Robot (a MuJoCo model), got {type(robot).__name__}"
            )
        self.robot = robot
        self.weights = _checked_weights(QpWeights() if weights is None else weights)
        self.solver = check_solver(solver)
        self.tasks = tuple(tasks)
        self.limits = tuple(limits)
        for i, task in enumerate(self.tasks):
            if not isinstance(task, BaseTask):
                raise InvalidInputError(
                    f"tasks[{i}] must be a mink task (mink.Task subclass), got "
                    f"{type(task).__name__}"
                )
        for i, limit in enumerate(self.limits):
            if not isinstance(limit, mink.Limit):
                raise InvalidInputError(
                    f"limits[{i}] must be a mink limit (mink.Limit subclass), got "
                    f"{type(limit).__name__}"
                )
            if isinstance(limit, CollisionLimit) and limit.robot is not robot:
                raise InvalidInputError(f"limits[{i}] is a CollisionLimit of another robot")
        self.fast = bool(fast)
        model = robot.model
        self.n = robot.n
        self._shape = (robot.n,)
        self._daqp = self.solver == "daqp"
        self._no_rows = np.zeros((0, robot.n))
        self._sense = np.zeros(robot.n, dtype=np.intc)
        # The robot's one Configuration (a MuJoCo data costs ~0.4 ms to allocate); every solve
        # sets the robot's joints before any use.
        self.configuration = robot.configuration()
        self._data = self.configuration.data
        self._qpos = self._data.qpos
        self._qpos_adr = _index(robot.qpos_adr)
        self._dof = np.asarray(robot.dof_adr, dtype=np.intp)
        self._frozen = np.setdiff1d(np.arange(model.nq), robot.qpos_adr)
        self._frozen_qpos = model.qpos0[self._frozen].copy()
        self._objective = FastRowObjective(model, self._data, robot.site_id, self._dof)
        self._through_mink = bool(self.tasks) or not self.fast
        self._needs_update = self._through_mink or any(
            not isinstance(lim, CollisionLimit) for lim in self.limits
        )
        if not self.fast:
            self._frame = mink.FrameTask(robot.ee_site, "site", 1.0, 1.0)
            self._damping = mink.DampingTask(model, 1.0)
            self._posture = mink.PostureTask(model, 1.0)
        user = [lim for lim in self.limits if not isinstance(lim, CollisionLimit)]
        if self.tasks or user:
            check_user_objects(
                model, self.tasks, user, lambda task: self._task_sum((task,)), self._limit_rows
            )

    # -- public API -----------------------------------------------------------------------------

    def solve(
        self,
        q: NDArray,
        T_target: NDArray,
        lo: NDArray,
        hi: NDArray,
        posture: NDArray | None = None,
        weights: QpWeights | None = None,
        origin: NDArray | None = None,
    ) -> NDArray | None:
        """The row's joint displacement ``dq`` (n,) toward ``T_target``, or None if infeasible.

        Args:
            q: The robot's configuration (n,).
            T_target: The 4x4 target ``T_world_ee``.
            lo: Lower bound of the box on ``dq`` (n,).
            hi: Upper bound of the box on ``dq`` (n,).
            posture: A joint displacement reference (n,) (a ``PostureTask`` with target
                ``q + posture``), or None for no posture task.
            weights: Weights of this call instead of :attr:`weights`.
            origin: Where the row started, when a row takes several solves (``q`` is then an
                intermediate configuration): the limits bound the row's whole displacement
                ``q - origin + dq``, i.e. their rows ``G v <= h`` are taken at ``origin`` and
                become ``G dq <= h - G (q - origin)``. None: the row starts at ``q``.

        Returns:
            ``dq`` inside ``[lo, hi]`` (clipped to it), or None if the solver found no solution.

        Raises:
            InvalidInputError: Wrong shapes, or a user task or limit with the wrong shapes.
        """
        w = self.weights if weights is None else _checked_weights(weights)
        q, T_target, lo, hi, posture = self._checked(q, T_target, lo, hi, posture)
        self._set(q)
        target = wxyz_xyz(T_target[:3, :3].ravel(), T_target[:3, 3])
        if self._through_mink:
            H, c = self._mink_objective(target, w, posture)
        else:
            H, c = self._objective.objective(target, w, posture)
        if self.limits or not self._daqp:
            G, h = self._limit_rows_from(q, origin) if self.limits else (None, None)
            return solve_box_qp(H, c, lo, hi, G, h, self.solver)
        x, _, exitflag, _ = daqp.solve(H, c, self._no_rows, hi, lo, self._sense)
        if exitflag <= 0:
            return None
        return np.minimum(np.maximum(x, lo, out=x), hi, out=x)

    def inequalities(self, q: ArrayLike, margin_scale: float = 1.0) -> tuple[NDArray, NDArray]:
        """The user limits' (and collision limit's) rows ``G dq <= h`` at ``q``, ``dt = 1``.

        Args:
            q: The robot's configuration (n,).
            margin_scale: The share of its safety margin a collision limit's rows keep
                (:meth:`~sclerp_qp.ik.collision.ObstacleAvoidance.__call__`): 1 for a row QP,
                less for a known small displacement.

        Returns:
            ``(G, h)`` with ``G`` of shape (m, n) on the robot's dofs and ``h`` (m,); ``m = 0``
            without active rows. Rows without a bound (``h = inf``) are left out.
        """
        q = self.robot.check_q(q)
        self._set(q)
        G, h = self._rows(q, margin_scale)
        if G is None:
            return np.zeros((0, self.n)), np.zeros(0)
        return G, h

    # -- internals ------------------------------------------------------------------------------

    def _checked(
        self,
        q: NDArray,
        T_target: NDArray,
        lo: NDArray,
        hi: NDArray,
        posture: NDArray | None,
    ) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray | None]:
        """The arguments as float arrays, ``lo`` and ``hi`` C-contiguous float64 (DAQP reads the
        raw buffers: a strided or integer array would be read as garbage, not refused).

        Raises:
            InvalidInputError: A wrong shape.
        """
        n = self._shape
        try:
            ok = q.shape == n and lo.shape == n and hi.shape == n and T_target.shape == (4, 4)
            ok = ok and (posture is None or posture.shape == n)
        except AttributeError:  # not arrays: convert, then check
            ok = False
        if not ok:
            q, lo, hi = (
                np.asarray(q, dtype=float),
                np.asarray(lo, dtype=float),
                np.asarray(hi, dtype=float),
            )
            T_target = np.asarray(T_target, dtype=float)
            posture = None if posture is None else np.asarray(posture, dtype=float)
            for name, a in (("q", q), ("lo", lo), ("hi", hi), ("posture", posture)):
                if a is not None and a.shape != n:
                    raise InvalidInputError(f"{name} must have shape {n}, got {a.shape}")
            if T_target.shape != (4, 4):
                raise InvalidInputError(f"T_target must be 4x4, got shape {T_target.shape}")
        return q, np.asarray(T_target, dtype=np.float64), c_float(lo), c_float(hi), posture

    def _set(self, q: NDArray) -> None:
        """Kinematics at ``q``: the configuration's full update only when mink code reads it."""
        self._qpos[self._qpos_adr] = q
        if self._frozen.size:  # the shared configuration may have been moved elsewhere
            self._qpos[self._frozen] = self._frozen_qpos
        if self._needs_update:
            self.configuration.update()
        else:
            mujoco.mj_kinematics(self.robot.model, self._data)
            mujoco.mj_comPos(self.robot.model, self._data)

    def _mink_objective(
        self, target: NDArray, weights: QpWeights, posture: NDArray | None
    ) -> tuple[NDArray, NDArray]:
        """The default tasks (by hand, or mink's objects) plus the user tasks, robot block."""
        cfg = self.configuration
        if self.fast:
            H, c = self._objective.objective(target, weights, posture)
        else:
            self._frame.set_target(mink.SE3(wxyz_xyz=target))
            self._frame.set_position_cost(weights.position)
            self._frame.set_orientation_cost(weights.orientation)
            self._damping.set_cost(np.sqrt(weights.damping))
            default: list[BaseTask] = [self._frame, self._damping]
            if posture is not None:
                qpos = cfg.q
                qpos[self._qpos_adr] += posture
                self._posture.set_target(qpos)
                self._posture.set_cost(np.sqrt(weights.posture))
                default.append(self._posture)
            H, c = self._task_sum(default)
        if self.tasks:
            H_user, c_user = self._task_sum(self.tasks)
            H, c = H + H_user, c + c_user
        return H, c

    def _task_sum(self, tasks: Sequence[BaseTask]) -> tuple[NDArray, NDArray]:
        """Sum of the tasks' objectives, the robot's block, each checked for its shape."""
        nv, dof = self.robot.model.nv, self._dof
        H, c = np.zeros((self.n, self.n)), np.zeros(self.n)
        for task in tasks:
            H_t, c_t = task.compute_qp_objective(self.configuration)
            H_t, c_t = np.asarray(H_t, dtype=float), np.asarray(c_t, dtype=float)
            if H_t.shape != (nv, nv) or c_t.shape != (nv,):
                raise InvalidInputError(
                    f"task {type(task).__name__} returned H of shape {H_t.shape} and c of shape "
                    f"{c_t.shape}; the model has nv = {nv} (build the task on robot.model)"
                )
            H += H_t[np.ix_(dof, dof)]
            c += c_t[dof]
        return H, c

    def _limit_rows_from(
        self, q: NDArray, origin: NDArray | None
    ) -> tuple[NDArray | None, NDArray | None]:
        """The limit rows for a displacement from ``q`` of a row that started at ``origin``."""
        if origin is None or origin is q:
            return self._rows(q)
        origin = np.asarray(origin, dtype=float)
        self._set(origin)
        G, h = self._rows(origin)
        self._set(q)
        if G is None:
            return G, h
        return G, h - G @ (q - origin)

    def _rows(self, q: NDArray, margin_scale: float = 1.0) -> tuple[NDArray | None, NDArray | None]:
        """The stacked limit rows on the robot's dofs, or ``(None, None)`` without any."""
        G_parts, h_parts = [], []
        for limit in self.limits:
            if isinstance(limit, CollisionLimit):
                rows = limit.rows(q, margin_scale)
                if rows is None:
                    continue
                G, h = rows
            else:
                G, h = self._limit_rows(limit)
                if G is None:
                    continue
            G_parts.append(G)
            h_parts.append(h)
        if not G_parts:
            return None, None
        G = np.vstack(G_parts)
        h = np.concatenate(h_parts)
        bounded = h < np.inf
        if not bounded.all():
            G, h = G[bounded], h[bounded]
        if len(h) == 0:
            return None, None
        return G, h

    def _limit_rows(self, limit: mink.Limit) -> tuple[NDArray | None, NDArray | None]:
        """One mink limit's rows at the configuration, checked, on the robot's columns."""
        constraint = limit.compute_qp_inequalities(self.configuration, DT)
        if constraint.inactive:
            return None, None
        nv = self.robot.model.nv
        name = type(limit).__name__
        if constraint.G is None or constraint.h is None:
            raise InvalidInputError(f"limit {name} returned only one of G and h")
        G = np.asarray(constraint.G, dtype=float)
        h = np.asarray(constraint.h, dtype=float)
        if G.ndim != 2 or G.shape[1] != nv or h.shape != (G.shape[0],):
            raise InvalidInputError(
                f"limit {name} returned G of shape {G.shape} and h of shape {h.shape}; "
                f"expected G (m, nv = {nv}) and h (m,) (build the limit on robot.model)"
            )
        if not (np.all(np.isfinite(G)) and not np.any(np.isnan(h))):
            raise InvalidInputError(f"limit {name} returned NaN or inf in G, or NaN in h")
        return G[:, self._dof], h


def _checked_weights(weights: QpWeights) -> QpWeights:
    if not isinstance(weights, QpWeights):
        raise InvalidInputError(f"weights must be a QpWeights, got {type(weights).__name__}")
    return weights


def _index(adr: NDArray) -> slice | NDArray:
    """A slice when the addresses are consecutive (faster to index with), else the array."""
    adr = np.asarray(adr, dtype=np.intp)
    if np.array_equal(adr, np.arange(adr[0], adr[0] + len(adr))):
        return slice(int(adr[0]), int(adr[0]) + len(adr))
    return adr
