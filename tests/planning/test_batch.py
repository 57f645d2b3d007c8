"""plan_many: the same results as planning one by one, on every backend; failures are results."""

from __future__ import annotations

import dataclasses
import os
import threading
import time
from pathlib import Path

import mink
import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.errors import InvalidInputError, UnknownChoiceError
from sclerp_qp.planning import backends
from sclerp_qp.planning.batch import plan_many

ARM = sq.robots.get("baxter")
SCENES = Path(__file__).resolve().parents[2] / "scenes"


def _mixed_jobs() -> list[tuple]:
    """24 jobs: global and local moves, goal lists, a start outside the limits, a bad goal."""
    rng = np.random.default_rng(13)
    lo, hi = ARM.lower, ARM.upper
    margin = 0.05 * (hi - lo)

    def inside() -> np.ndarray:
        return rng.uniform(lo + margin, hi - margin)

    jobs: list[tuple] = []
    for _ in range(9):
        jobs.append((inside(), ARM.fk(inside())))
    for _ in range(9):
        q = inside()
        jobs.append((q, ARM.fk(np.clip(q + rng.uniform(-0.5, 0.5, ARM.n), lo, hi))))
    for _ in range(3):
        q = inside()
        goals = [ARM.fk(np.clip(q + rng.uniform(-0.4, 0.4, ARM.n), lo, hi)) for _ in range(2)]
        jobs.append((q, goals))
    outside = inside()
    outside[3] = lo[3] - 0.2
    jobs.append((outside, ARM.fk(inside())))
    jobs.append((inside(), np.ones((4, 4))))
    jobs.append((inside()[:3], ARM.fk(inside())))
    return jobs


JOBS = _mixed_jobs()


def _one_by_one(jobs: list[tuple], method: str = "qp") -> list:
    out = []
    for q, goal in jobs:
        try:
            if isinstance(goal, list):
                out.append(sq.plan_sequence(ARM, q, goal, method))
            else:
                out.append(sq.plan(ARM, q, goal, method))
        except sq.SclerpQPError as exc:
            out.append(exc)
    return out


@pytest.fixture(scope="module")
def reference() -> list:
    return _one_by_one(JOBS)


def _assert_same(expected, got) -> None:
    """Every field but the wall time; an expected exception is an ERROR result naming it."""
    if isinstance(expected, list):
        assert isinstance(got, list) and len(got) == len(expected)
        for e, g in zip(expected, got, strict=True):
            _assert_same(e, g)
        return
    if isinstance(expected, Exception):
        assert got.status is sq.Status.ERROR and not got.success
        assert type(expected).__name__ in got.message and str(expected) in got.message
        return
    for field in dataclasses.fields(sq.PlanResult):
        if field.name == "seconds":
            continue
        a, b = getattr(expected, field.name), getattr(got, field.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b, err_msg=field.name)
        else:
            assert a == b, field.name


@pytest.mark.slow
def test_the_jobs_are_mixed(reference) -> None:
    statuses = {r.status for r in reference if isinstance(r, sq.PlanResult)}
    assert len(JOBS) == 24
    assert sum(isinstance(r, Exception) for r in reference) == 3
    assert sum(isinstance(r, list) for r in reference) == 3
    assert sq.Status.REACHED in statuses and len({r.repair for r in reference[:18]}) > 1


@pytest.mark.slow
@pytest.mark.parametrize(("backend", "workers"), [("serial", None), ("process", 2)])
def test_plan_many_equals_planning_one_by_one(reference, backend: str, workers) -> None:
    calls: list[tuple[int, int]] = []
    results = plan_many(
        ARM, JOBS, workers=workers, backend=backend, progress=lambda *a: calls.append(a)
    )
    assert len(results) == len(JOBS)
    for expected, got in zip(reference, results, strict=True):
        _assert_same(expected, got)
    assert calls == [(k, len(JOBS)) for k in range(1, len(JOBS) + 1)]


@pytest.mark.slow
def test_pinv_on_the_process_pool_equals_serial() -> None:
    jobs = JOBS[9:14]
    for expected, got in zip(
        _one_by_one(jobs, "pinv"), plan_many(ARM, jobs, "pinv", workers=2), strict=True
    ):
        _assert_same(expected, got)


@pytest.mark.slow
def test_obstacles_on_the_process_pool_equal_serial() -> None:
    # The workers build their clearance models from the unpickled robot's spec.
    scene = sq.Robot.from_mjcf(SCENES / "baxter_obstacle.xml", ee_site="ee")
    options = {"obstacles": ("ball", sq.Sphere((0.5, 0.2, 0.6), 0.05)), "clearance": 0.01}
    jobs = JOBS[9:12]
    results = plan_many(scene, jobs, workers=2, **options)
    for (q, T), got in zip(jobs, results, strict=True):
        expected = sq.plan(scene, q, T, **options)
        assert expected.min_clearance is not None
        _assert_same(expected, got)


def test_a_failing_job_is_an_error_result_with_its_start_row() -> None:
    q_ok = (ARM.lower + ARM.upper) / 2.0
    bad_goal, short_start = plan_many(
        ARM, [(q_ok, np.ones((4, 4))), (q_ok[:3], ARM.fk(q_ok))], backend="serial"
    )
    assert bad_goal.status is sq.Status.ERROR and str(bad_goal.status) == "error"
    assert "InvalidTransformError" in bad_goal.message
    np.testing.assert_array_equal(bad_goal.q, q_ok[None])
    np.testing.assert_array_equal(bad_goal.poses[0], ARM.fk(q_ok))
    np.testing.assert_array_equal(bad_goal.T_goal, np.ones((4, 4)))  # the goal as given
    assert np.isnan(bad_goal.final_position_error) and bad_goal.iterations == 0
    assert short_start.q.shape == (0, ARM.n) and "InvalidConfigurationError" in short_start.message
    np.testing.assert_array_equal(short_start.T_goal, ARM.fk(q_ok))


def test_a_failing_goal_list_gives_an_error_result_per_goal() -> None:
    q_out = ARM.lower - 0.1
    (results,) = plan_many(ARM, [(q_out, [ARM.fk(ARM.q_home)] * 3)], backend="serial")
    assert [r.status for r in results] == [sq.Status.ERROR] * 3


def _dies(context: object, job: int) -> int:
    if job == 3:
        os._exit(3)  # a worker that crashes (a segfault would look the same to the pool)
    time.sleep(0.05)
    return job


def _lost(context: object, job: int, exc: BaseException) -> str:
    return f"lost: {type(exc).__name__}"


@pytest.mark.slow
def test_a_dead_worker_fails_its_job_alone_not_the_batch() -> None:
    calls: list[tuple[int, int]] = []
    out = backends.map_jobs(
        _dies, None, list(range(8)), _lost, "process", 2, lambda *a: calls.append(a)
    )
    # loky's TerminatedWorkerError, a BrokenProcessPool that names the worker's exit code
    assert out == [0, 1, 2, "lost: TerminatedWorkerError", 4, 5, 6, 7]
    assert calls == [(k, 8) for k in range(1, 9)]


class _DiesInWorker(mink.Limit):
    """A user limit that ends the process it runs in, unless that is the test's own."""

    def __init__(self, parent: int) -> None:
        self.parent = parent

    def compute_qp_inequalities(self, configuration, dt):
        if os.getpid() != self.parent:
            os._exit(3)
        return mink.Constraint()


@pytest.mark.slow
def test_a_worker_that_dies_in_a_plan_gives_an_error_result_on_one_line() -> None:
    (res,) = plan_many(ARM, [JOBS[9]], workers=1, limits=[_DiesInWorker(os.getpid())])
    assert res.status is sq.Status.ERROR and not res.success
    assert "TerminatedWorkerError" in res.message and "EXIT(3)" in res.message
    assert "\n" not in res.message
    np.testing.assert_array_equal(res.q, JOBS[9][0][None])


def _refuse_to_load() -> None:
    raise RuntimeError("this context cannot be unpickled")


class _Unloadable:
    """Pickles, but raises when unpickled: the pool's workers cannot start."""

    def __reduce__(self) -> tuple:
        return (_refuse_to_load, ())


@pytest.mark.slow
def test_a_context_that_cannot_be_loaded_fails_every_job_and_returns() -> None:
    out = backends.map_jobs(_dies, _Unloadable(), [0, 1, 2], _lost, "process", 2)
    assert out == ["lost: RuntimeError"] * 3


class _LockedLimit(mink.Limit):
    """A user limit holding a lock: it cannot travel to a worker."""

    def __init__(self) -> None:
        self.lock = threading.Lock()

    def compute_qp_inequalities(self, configuration, dt):
        return mink.Constraint()


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"backend": "threads"}, UnknownChoiceError, "valid choices: process, ray, serial"),
        ({"workers": 0}, InvalidInputError, "workers must be >= 1"),
        ({"workers": 1.5}, InvalidInputError, "workers must be a positive integer"),
        ({"method": "newton"}, UnknownChoiceError, "valid choices: pinv, qp"),
        ({"solvr": "osqp"}, UnknownChoiceError, "unknown option 'solvr'"),
        ({"max_step": -1.0}, InvalidInputError, "max_step must be a positive number"),
        ({"address": "auto"}, InvalidInputError, "needs backend='ray'"),
        ({"progress": "x"}, InvalidInputError, "progress must be None or a callable"),
        ({"progress": 3, "backend": "serial"}, InvalidInputError, "progress must be None or a"),
        ({"limits": [_LockedLimit()]}, InvalidInputError, "do not pickle"),
    ],
)
def test_bad_batch_arguments_raise_at_once(kwargs, error, message) -> None:
    with pytest.raises(error, match=message):
        plan_many(ARM, JOBS[:2], **kwargs)


@pytest.mark.parametrize(
    ("jobs", "message"),
    [
        ("abc", "jobs must be a sequence"),
        ([(ARM.q_home,)], r"jobs\[0\] must be a pair"),
        ([(ARM.q_home, ARM.fk(ARM.q_home)), ARM.q_home], r"jobs\[1\] must be a pair"),
    ],
)
def test_a_job_that_is_not_a_pair_raises_at_once(jobs, message) -> None:
    with pytest.raises(InvalidInputError, match=message):
        plan_many(ARM, jobs, backend="serial")


def test_no_jobs_no_results() -> None:
    assert plan_many(ARM, [], backend="process") == []


@pytest.mark.slow
def test_ray_backend_equals_planning_one_by_one(reference) -> None:
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        picked = [0, 9, 10, 18, 21, 23]
        results = plan_many(ARM, [JOBS[i] for i in picked], backend="ray", workers=2)
        for i, got in zip(picked, results, strict=True):
            _assert_same(reference[i], got)
    finally:
        ray.shutdown()
