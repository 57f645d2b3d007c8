"""Where a batch runs: in this process, on a reusable process pool (loky), or on Ray.

:func:`map_jobs` applies ``work(context, job)`` to every job and returns the outcomes in the order
of the jobs. ``context`` (the robot, the options) is pickled once (cloudpickle: what a script
defines in ``__main__`` travels by value, so no ``if __name__ == "__main__":`` guard is needed)
and read once by each worker: from a file of the batch's folder on the process pool, or as one
Ray object (``ray.put``) that each Ray actor reads once. ``work`` should turn a failing job into an
outcome itself; what still goes wrong around it (a worker process that dies, a lost Ray actor)
becomes ``failed(context, job, exception)``, computed here, so that a batch always completes. On
the process pool that is the dead worker's job alone (the jobs beside it are retried); on Ray, the
jobs of the lost actor's call.

The process pool is loky's reusable executor (``loky.get_reusable_executor``): its workers
outlive a batch by :data:`POOL_IDLE_SECONDS`, so that the next batch starts no process.

Ctrl-C stops the batch: the pool's workers ignore SIGINT and are killed, the Ray actors are
killed (a local Ray itself keeps running), and ``KeyboardInterrupt`` reaches the caller.
"""

from __future__ import annotations

import os
import pickle
import shutil
import signal
import tempfile
from collections.abc import Callable, Sequence
from concurrent.futures import as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any, TypeVar

import cloudpickle
import loky
import numpy as np

from .._checks import shown
from ..errors import InvalidInputError, MissingDependencyError, UnknownChoiceError

BACKENDS = ("serial", "process", "ray")
"""Where a batch can run."""

RAY_EXTRA = "pip install 'sclerp_qp[ray]'"
"""How to install the optional Ray backend."""

RAY_TASKS_PER_ACTOR = 2
"""Calls queued on each Ray actor at a time, so that an actor never waits for the driver."""

RAY_MAX_CHUNK = 16
"""The most jobs one Ray call carries: chunks cut the driver's cost per job (about 1 ms a call
here) for short jobs, while a quarter of an actor's share keeps the load balanced."""

Context = TypeVar("Context")
Job = TypeVar("Job")
Outcome = TypeVar("Outcome")
Work = Callable[[Any, Any], Any]
"""``work(context, job) -> outcome``: a module-level function."""
Failed = Callable[[Any, Any, BaseException], Any]
"""``failed(context, job, exception) -> outcome`` for a job whose worker was lost."""
Progress = Callable[[int, int], None]
"""``progress(done, total)``, called after every finished job."""


def check_backend(
    backend: str,
    workers: int | None,
    address: str | None = None,
    progress: Progress | None = None,
) -> None:
    """Raise for an unknown backend, ``workers < 1``, an ``address`` without Ray, or a
    ``progress`` that is not callable.

    Raises:
        UnknownChoiceError: ``backend`` is not one of :data:`BACKENDS`.
        InvalidInputError: ``workers`` is not a positive integer, ``address`` is given for a
            backend other than ``"ray"``, or ``progress`` is neither None nor callable.
    """
    if progress is not None and not callable(progress):
        raise InvalidInputError(
            f"progress must be None or a callable taking (done, total), got {shown(progress)}"
        )
    if backend not in BACKENDS:
        raise UnknownChoiceError("backend", backend, BACKENDS)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)):
        raise InvalidInputError(f"workers must be a positive integer or None, got {shown(workers)}")
    if workers is not None and workers < 1:
        raise InvalidInputError(f"workers must be >= 1, got {workers}")
    if address is not None and backend != "ray":
        raise InvalidInputError(
            f"address joins a Ray cluster; it needs backend='ray', not {backend!r}"
        )


def cpu_count() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def map_jobs(
    work: Work,
    context: Context,
    jobs: Sequence[Job],
    failed: Failed,
    backend: str = "process",
    workers: int | None = None,
    progress: Progress | None = None,
    address: str | None = None,
) -> list[Outcome]:
    """``[work(context, job) for job in jobs]``, on ``backend``.

    Args:
        work: ``work(context, job) -> outcome``, a module-level function.
        context: What every job needs (e.g. the robot and the options); must pickle for the
            ``process`` and ``ray`` backends.
        jobs: The jobs; each must pickle for the ``process`` and ``ray`` backends.
        failed: The outcome of a job whose worker died (or any error outside ``work``).
        backend: ``"serial"``, ``"process"`` or ``"ray"``.
        workers: Worker processes or Ray actors; None means one per CPU (``process``: of this
            machine; ``ray``: of the cluster). Never more than there are jobs.
        progress: Called with ``(done, total)`` after every finished job.
        address: The Ray cluster to join (``ray.init(address=...)``) when Ray is not yet
            initialised; None starts a local Ray (``num_cpus=workers``) in that case.

    Returns:
        One outcome per job, in the order of ``jobs``.

    Raises:
        UnknownChoiceError, InvalidInputError: Bad ``backend``, ``workers`` or ``address``, or a
            context that does not pickle.
        MissingDependencyError: ``backend="ray"`` without Ray installed.
    """
    check_backend(backend, workers, address, progress)
    if not jobs:
        return []
    if backend == "serial":
        return _serial(work, context, jobs, failed, progress)
    payload = _pickled(context, backend)
    if backend == "process":
        return _process(work, payload, context, jobs, failed, workers, progress)
    return _ray(work, payload, context, jobs, failed, workers, progress, address)


def _pickled(context: object, backend: str) -> bytes:
    try:
        return cloudpickle.dumps(context)
    except (pickle.PicklingError, TypeError, AttributeError) as exc:
        raise InvalidInputError(
            f"backend {backend!r} sends the robot and the options to other processes, "
            f"but they do not pickle: {exc}"
        ) from exc


class _Tally:
    """Counts finished jobs and reports them."""

    def __init__(self, total: int, progress: Progress | None) -> None:
        self.total, self.done, self._progress = total, 0, progress

    def tick(self) -> None:
        self.done += 1
        if self._progress is not None:
            self._progress(self.done, self.total)


def _serial(
    work: Work, context: object, jobs: Sequence, failed: Failed, progress: Progress | None
) -> list:
    tally, out = _Tally(len(jobs), progress), []
    for job in jobs:
        try:
            out.append(work(context, job))
        except Exception as exc:
            out.append(failed(context, job, exc))
        tally.tick()
    return out


# --- the process pool (loky) ---------------------------------------------------------------------

POOL_IDLE_SECONDS = 60.0
"""Seconds an idle worker of the reusable process pool waits for the next batch before it exits:
a later ``plan_many`` within this time starts no process."""

_STARTED, _FINISHED = 1, 2
"""A job's flag in the batch's shared flags file: it started, it finished (0: neither)."""

_worker_batch: dict[str, Any] = {}
"""In a worker: the folder of the batch it serves, its unpickled context and its flags."""


def shutdown_pool() -> None:
    """End the reusable process pool's workers now (the next batch starts new ones)."""
    loky.get_reusable_executor(initializer=_ignore_sigint).shutdown(wait=True, kill_workers=True)


def _ignore_sigint() -> None:
    """Pool initializer: Ctrl-C is the parent's to handle (it ends the workers)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class _Shared:
    """A batch's folder: the pickled context, read once by each worker, and a flag per job (a
    shared memory map), where a worker marks the jobs it starts and finishes, so that a worker's
    death names its suspects."""

    def __init__(self, payload: bytes, jobs: int) -> None:
        self.folder = tempfile.mkdtemp(prefix="sclerp_qp_batch_")
        Path(self.folder, "context.pickle").write_bytes(payload)
        self.flags = np.memmap(Path(self.folder, "flags"), np.int8, "w+", shape=(jobs,))

    def close(self) -> None:
        del self.flags
        shutil.rmtree(self.folder, ignore_errors=True)


def _attach(folder: str) -> tuple[Any, Any]:
    """The context and flags of the batch in ``folder``, loaded once per worker and batch."""
    if _worker_batch.get("folder") != folder:
        _worker_batch.clear()
        context = pickle.loads(Path(folder, "context.pickle").read_bytes())
        flags = np.memmap(Path(folder, "flags"), np.int8, "r+")
        _worker_batch.update(folder=folder, context=context, flags=flags)
    return _worker_batch["context"], _worker_batch["flags"]


def _run_in_worker(work: Work, folder: str, index: int, job: object) -> object:
    context, flags = _attach(folder)
    flags[index] = _STARTED
    try:
        return work(context, job)
    finally:
        flags[index] = _FINISHED


def _process(
    work: Work,
    payload: bytes,
    context: object,
    jobs: Sequence,
    failed: Failed,
    workers: int | None,
    progress: Progress | None,
) -> list:
    """The jobs on loky's reusable process pool; a pool that breaks (a worker died) is replaced.

    The jobs that had started but not finished when a worker died are the suspects: each is
    retried alone in a pool of one, and fails only if it breaks that one too. The jobs that had
    not started go to a fresh pool. A pool that breaks with no job started (its workers cannot
    start) fails the rest.
    """
    count = min(workers or cpu_count(), len(jobs))
    out: list = [None] * len(jobs)
    tally = _Tally(len(jobs), progress)
    shared = _Shared(payload, len(jobs))
    try:
        queue, alone = list(range(len(jobs))), []
        while queue or alone:
            isolated = not queue
            batch = [alone.pop(0)] if isolated else queue
            shared.flags[batch] = 0
            run = _PoolRun(work, shared.folder, context, jobs, failed, out, tally)
            unfinished, broken = run.map(batch, 1 if isolated else min(count, len(batch)))
            queue = []
            if broken is None:
                continue
            suspects = [i for i in unfinished if shared.flags[i] == _STARTED]
            if isolated or not suspects:
                for i in unfinished:
                    out[i] = failed(context, jobs[i], broken)
                    tally.tick()
            else:
                alone += suspects
                queue = [i for i in unfinished if i not in suspects]
    finally:
        shared.close()
    return out


class _PoolRun:
    """Some of the jobs on the reusable pool; what finished is written into ``out``."""

    def __init__(
        self,
        work: Work,
        folder: str,
        context: object,
        jobs: Sequence,
        failed: Failed,
        out: list,
        tally: _Tally,
    ) -> None:
        self.work, self.folder, self.context, self.jobs = work, folder, context, jobs
        self.failed, self.out, self.tally = failed, out, tally

    def map(self, batch: Sequence[int], size: int) -> tuple[list[int], Exception | None]:
        """Run ``batch`` on ``size`` workers; return the jobs left unfinished and the pool's
        error (None if it did not break)."""
        pool = loky.get_reusable_executor(
            max_workers=size, timeout=POOL_IDLE_SECONDS, initializer=_ignore_sigint
        )
        unfinished: list[int] = []
        broken: Exception | None = None
        futures: dict = {}
        try:
            for i in batch:
                futures[pool.submit(_run_in_worker, self.work, self.folder, i, self.jobs[i])] = i
            for future in as_completed(futures):
                i = futures[future]
                try:
                    self.out[i] = future.result()
                except BrokenProcessPool as exc:
                    broken = exc
                    unfinished.append(i)
                    continue
                except Exception as exc:  # raised outside ``work``'s own handling
                    self.out[i] = self.failed(self.context, self.jobs[i], exc)
                self.tally.tick()
        except BaseException:  # Ctrl-C: nothing more starts, the workers end at once
            for future in futures:
                future.cancel()
            pool.shutdown(wait=False, kill_workers=True)
            raise
        return sorted(unfinished), broken


# --- Ray ----------------------------------------------------------------------------------------


def import_ray() -> Any:
    """The ``ray`` module.

    Raises:
        MissingDependencyError: If Ray is not installed (names the extra to install).
    """
    try:
        import ray
    except ImportError as exc:
        raise MissingDependencyError(
            f"backend 'ray' needs Ray, which is not installed: {RAY_EXTRA}"
        ) from exc
    return ray


class _RayWorker:
    """One Ray actor: holds the unpickled context and runs chunks of jobs on it."""

    def __init__(self, payload: bytes) -> None:
        self._context = pickle.loads(payload)

    def run(self, work: Work, chunk: Sequence[object]) -> list[object]:
        return [work(self._context, job) for job in chunk]


def ray_chunk(jobs: int, actors: int) -> int:
    """Jobs per Ray call: a quarter of each actor's share, 1 to :data:`RAY_MAX_CHUNK`."""
    return max(1, min(RAY_MAX_CHUNK, jobs // (4 * actors)))


def _ray(
    work: Work,
    payload: bytes,
    context: object,
    jobs: Sequence,
    failed: Failed,
    workers: int | None,
    progress: Progress | None,
    address: str | None,
) -> list:
    ray = import_ray()
    if not ray.is_initialized():
        local = address is None and "RAY_ADDRESS" not in os.environ
        ray.init(address=address, num_cpus=workers if local else None, include_dashboard=False)
    count = min(workers or int(ray.cluster_resources().get("CPU", 1)), len(jobs))
    shared = ray.put(payload)
    actor_class = ray.remote(num_cpus=1)(_RayWorker)
    actors = [actor_class.remote(shared) for _ in range(count)]
    size = ray_chunk(len(jobs), count)
    chunks = iter([range(i, min(i + size, len(jobs))) for i in range(0, len(jobs), size)])
    out: list = [None] * len(jobs)
    tally = _Tally(len(jobs), progress)
    pending: dict[Any, tuple[range, Any]] = {}

    def submit(actor: Any) -> None:
        chunk = next(chunks, None)
        if chunk is not None:
            pending[actor.run.remote(work, [jobs[i] for i in chunk])] = (chunk, actor)

    try:
        for _ in range(RAY_TASKS_PER_ACTOR):
            for actor in actors:
                submit(actor)
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                chunk, actor = pending.pop(ref)
                try:
                    for i, outcome in zip(chunk, ray.get(ref), strict=True):
                        out[i] = outcome
                        tally.tick()
                    submit(actor)
                except Exception as exc:  # the actor died: its jobs fail, the others go on
                    for i in chunk:
                        out[i] = failed(context, jobs[i], exc)
                        tally.tick()
                    actors = [a for a in actors if a is not actor]
                    if actors:
                        submit(actors[chunk.start % len(actors)])
        lost = RuntimeError("no Ray actor is left to run the job")
        for chunk in chunks:
            for i in chunk:
                out[i] = failed(context, jobs[i], lost)
                tally.tick()
    finally:  # also on Ctrl-C: killing an actor stops the job it runs
        for actor in actors:
            ray.kill(actor)
    return out
