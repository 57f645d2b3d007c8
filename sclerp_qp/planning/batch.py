"""Plan many paths at once: in this process, on a process pool, or on a Ray cluster.

:func:`plan_many` is :func:`~sclerp_qp.planning.planner.plan` (or ``plan_sequence``) applied to
every job, with the same results: planning is deterministic (the random starts of the repair are
seeded by ``PlanOptions.seed`` in every job, not per worker), so a result depends on its job alone,
not on the worker or the order. Only ``seconds``, the wall time of each plan, differs.

Example:
    >>> import numpy as np
    >>> import sclerp_qp as sq
    >>> arm = sq.robots.get("panda")
    >>> q0 = (arm.lower + arm.upper) / 2
    >>> jobs = [(q0, arm.fk(q0 + d)) for d in (0.1, 0.2)]
    >>> [str(r.status) for r in sq.plan_many(arm, jobs, backend="serial")]
    ['reached', 'reached']
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidInputError, SclerpQPError
from ..robot.kinematic import Kinematic
from .backends import Progress, check_backend, map_jobs
from .planner import plan, plan_sequence
from .result import PlanResult, Status

Outcome = PlanResult | list[PlanResult]
"""A job's outcome: one result for a goal pose, one per goal for a goal list."""


class _Batch(NamedTuple):
    """What every job of a batch shares; travels to each worker once."""

    robot: Kinematic
    method: str
    options: dict[str, Any]


class _Job(NamedTuple):
    """One job: a start and either one goal pose or a list of them."""

    q_start: Any
    goal: Any
    sequence: bool


def plan_many(
    robot: Kinematic,
    jobs: Sequence[tuple[ArrayLike, ArrayLike | Sequence[ArrayLike]]],
    method: str = "qp",
    workers: int | None = None,
    backend: str = "process",
    progress: Progress | None = None,
    *,
    address: str | None = None,
    **options: object,
) -> list[Outcome]:
    """Plan every job and return the results in the order of ``jobs``.

    Each job is a pair ``(q_start, T_goal)``, planned by :func:`plan`, or ``(q_start, goals)``
    with a list of 4x4 poses, planned by :func:`plan_sequence`. The results equal planning the
    jobs one by one, apart from ``seconds``. A job that raises (a start outside the limits, a
    goal that is not a rigid transform, a bug) becomes a result with status
    :attr:`~sclerp_qp.Status.ERROR` whose message names the exception; the batch goes on.

    Backends:

    - ``"serial"``: in this process, one job after the other.
    - ``"process"``: loky's reusable process pool, one worker per CPU by default; the robot is
      pickled once (cloudpickle) and unpickled once per worker. A script needs no
      ``if __name__ == "__main__":`` guard; the workers stay for the next batch
      (:data:`~sclerp_qp.planning.backends.POOL_IDLE_SECONDS`).
    - ``"ray"``: Ray actors (``pip install 'sclerp_qp[ray]'``), one per CPU of the cluster by
      default, each reading the robot once from Ray's object store. Without a connected Ray,
      ``ray.init`` starts a local one (``num_cpus=workers``), or joins ``address``; it is left
      running for later batches (``ray.shutdown()`` ends it). Every node needs sclerp_qp.

    A :class:`~sclerp_qp.Robot` pickles from its model text (one built with ``Robot.from_spec``
    as its compiled model), so copies plan bit for bit as the original (a ``from_spec`` robot's
    obstacle-clearance model, compiled from its spec, only to about 1e-6 m).
    Ctrl-C stops the workers and raises ``KeyboardInterrupt``.

    Args:
        robot: The robot (:class:`sclerp_qp.Robot`; picklable for the parallel backends).
        jobs: ``(q_start, T_goal)`` or ``(q_start, [T_goal, ...])`` pairs.
        method: ``"qp"`` or ``"pinv"``, as in :func:`plan`.
        workers: Worker processes or Ray actors (>= 1), or None for one per CPU.
        backend: ``"serial"``, ``"process"`` (default) or ``"ray"``.
        progress: Called with ``(done, total)`` after every finished job.
        address: The Ray cluster to join (``backend="ray"`` only), e.g. ``"auto"`` or
            ``"ray://head:10001"``.
        **options: Fields of :class:`~sclerp_qp.PlanOptions`, the same for every job.

    Returns:
        Per job, a :class:`PlanResult` (or a list of them for a goal list), in order.

    Raises:
        UnknownChoiceError: An unknown backend, method or option (checked before any job runs).
        InvalidInputError: ``workers < 1``, a job that is not a pair, ``address`` without Ray,
            a ``progress`` that is not callable, options or a robot that do not pickle for a
            parallel backend, or a bad option value.
        MissingDependencyError: ``backend="ray"`` without Ray installed.
    """
    check_backend(backend, workers, address, progress)
    batch = _Batch(robot, method, dict(options))
    _check_options(batch)
    parsed = [_job(job, i) for i, job in enumerate(_as_list(jobs))]
    return map_jobs(
        _run, batch, parsed, _failed, backend, workers, progress=progress, address=address
    )


def _as_list(jobs: object) -> list:
    if isinstance(jobs, (str, bytes)) or not hasattr(jobs, "__len__"):
        raise InvalidInputError(
            f"jobs must be a sequence of (q_start, T_goal) pairs, got {type(jobs).__name__}"
        )
    return list(jobs)  # type: ignore[call-overload]


def _job(job: object, index: int) -> _Job:
    """Check that ``job`` is a pair; whether its goal is one pose or a list of them."""
    if isinstance(job, (str, bytes, dict)) or not hasattr(job, "__len__") or len(job) != 2:  # type: ignore[arg-type]
        raise InvalidInputError(
            f"jobs[{index}] must be a pair (q_start, T_goal) or (q_start, [T_goal, ...]), "
            f"got {_describe(job)}"
        )
    q_start, goal = job  # type: ignore[misc]
    return _Job(q_start, goal, _is_goal_list(goal))


def _describe(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else f"a {type(value).__name__} of length {_length(value)}"


def _length(value: object) -> object:
    return len(value) if hasattr(value, "__len__") else "?"  # type: ignore[arg-type]


def _is_goal_list(goal: object) -> bool:
    """A stack of poses (k, 4, 4) or a list whose first entry is a 4x4 matrix."""
    if isinstance(goal, np.ndarray):
        return goal.ndim == 3
    if isinstance(goal, (list, tuple)) and goal:
        try:
            return np.ndim(goal[0]) == 2
        except ValueError:  # a ragged first entry
            return False
    return False


def _check_options(batch: _Batch) -> None:
    """Check the method and the options once, before any job, by planning a move of length 0.

    ``plan`` validates its arguments before it plans; a start at the middle of the limits with
    its own pose as the goal costs one row, and whatever ``plan`` refuses is refused here.
    """
    q = (np.asarray(batch.robot.lower, float) + np.asarray(batch.robot.upper, float)) / 2.0
    plan(batch.robot, q, batch.robot.kinematics(q)[0], batch.method, **batch.options)


def _run(batch: _Batch, job: _Job) -> Outcome:
    """Plan one job; an exception becomes an :attr:`Status.ERROR` result."""
    t0 = time.perf_counter()
    try:
        if job.sequence:
            return plan_sequence(batch.robot, job.q_start, job.goal, batch.method, **batch.options)
        return plan(batch.robot, job.q_start, job.goal, batch.method, **batch.options)
    except Exception as exc:
        return _failed(batch, job, exc, time.perf_counter() - t0)


def _failed(batch: _Batch, job: _Job, exc: BaseException, seconds: float = 0.0) -> Outcome:
    """The outcome of a job that raised ``exc``: one error result per goal."""
    kind = "the job raised" if isinstance(exc, SclerpQPError) else "the job failed with"
    text = " ".join(line.strip() for line in str(exc).splitlines() if line.strip())
    message = f"{kind} {type(exc).__name__}: {text}"
    if not job.sequence:
        return error_result(batch.robot, batch.method, job.q_start, job.goal, message, seconds)
    return [
        error_result(batch.robot, batch.method, job.q_start, goal, message, seconds)
        for goal in job.goal
    ]


def error_result(
    robot: Kinematic,
    method: str,
    q_start: object,
    T_goal: object,
    message: str,
    seconds: float = 0.0,
) -> PlanResult:
    """A :attr:`Status.ERROR` result: the start row alone if it is usable, figures NaN.

    Args:
        robot: The robot of the job.
        method: The method the job asked for.
        q_start: The job's start; used if it is a finite vector of the robot's length.
        T_goal: The job's goal; kept if it is a finite 4x4 matrix, else NaN.
        message: What went wrong.
        seconds: Time spent before the failure.
    """
    nan = float("nan")
    q = np.empty((0, robot.n))
    poses = np.empty((0, 4, 4))
    T_start = np.full((4, 4), nan)
    try:
        start = robot.check_q(q_start, "q_start")
        T_start = robot.kinematics(start)[0]
        q, poses = start[None, :], T_start[None]
    except Exception:  # an unusable start leaves no row
        pass
    return PlanResult(
        q=q,
        poses=poses,
        T_start=T_start,
        T_goal=_matrix_or_nan(T_goal),
        method=method,
        status=Status.ERROR,
        success=False,
        final_position_error=nan,
        final_orientation_error=nan,
        max_limit_violation=nan,
        violations=(),
        max_deviation_position=nan,
        max_deviation_orientation=nan,
        max_joint_step=nan,
        iterations=0,
        seconds=seconds,
        message=message,
    )


def _matrix_or_nan(T: object) -> NDArray[np.float64]:
    try:
        M = np.array(T, dtype=float)
    except (TypeError, ValueError):
        return np.full((4, 4), float("nan"))
    return M if M.shape == (4, 4) and np.all(np.isfinite(M)) else np.full((4, 4), float("nan"))
