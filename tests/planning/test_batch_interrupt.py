"""Ctrl-C during plan_many stops the workers and raises KeyboardInterrupt, for real.

A child Python process runs a batch whose last jobs each plan 200 global moves (minutes of work),
reports its worker PIDs once the first two short jobs have finished, and is sent SIGINT. The batch
must raise ``KeyboardInterrupt`` in the child soon after, and the workers must be gone while the
child (and, for Ray, its local Ray) still runs: a worker that kept computing, or a child that
waited for the running jobs, fails the test instead of passing slowly.
"""

from __future__ import annotations

import os
import queue
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest

import sclerp_qp

STARTED_WITHIN = {"process": 120.0, "ray": 300.0}
"""Seconds to wait for the child's "started" line: imports, worker start-up, two short jobs."""

INTERRUPTED_WITHIN = 60.0
"""Seconds from SIGINT to the child's "interrupted" line (a hang check, not a timing test)."""

GONE_WITHIN = 30.0
"""Seconds for the reported workers to disappear after the child printed "interrupted"."""

INTERRUPTED_EXIT = 3
"""The child's exit code when ``plan_many`` raised ``KeyboardInterrupt``."""

_CHILD = f"""
import multiprocessing
import signal
import sys

import numpy as np

import sclerp_qp as sq

# Python ignores SIGINT if it starts with SIGINT ignored (as a background job of a shell without
# job control, e.g. some CI runners); Ctrl-C raises KeyboardInterrupt in an interactive run.
signal.signal(signal.SIGINT, signal.default_int_handler)
backend = sys.argv[1]
arm = sq.robots.panda()
rng = np.random.default_rng(0)
margin = 0.05 * (arm.upper - arm.lower)


def inside():
    return rng.uniform(arm.lower + margin, arm.upper - margin)


q = inside()
short = (q, arm.fk(np.clip(q + 0.05, arm.lower, arm.upper)))
jobs = [short, short] + [(inside(), [arm.fk(inside()) for _ in range(200)]) for _ in range(2)]


def worker_pids():
    if backend == "process":
        return sorted(p.pid for p in multiprocessing.active_children())
    try:  # Ray has no public way to an actor's PID without its dashboard
        from ray._private import state

        actors = list(state.actors().values())
        alive = [a for a in actors if a["State"] == "ALIVE"]
        return sorted(a["Pid"] for a in alive if a["ActorClassName"] == "_RayWorker")
    except (ImportError, AttributeError, KeyError, TypeError):
        return ["unknown"]


def progress(done, total):
    if done == 2:  # both workers have started; each now plans a long job
        print("started", *worker_pids(), flush=True)


try:
    sq.plan_many(arm, jobs, backend=backend, workers=2, progress=progress)
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.stdin.readline()  # the test checks the workers while this process still runs
    sys.exit({INTERRUPTED_EXIT})
print("finished", flush=True)
"""


def _alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie (dead, waiting to be reaped)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by another user
        return True
    stat = Path(f"/proc/{pid}/stat")
    if not stat.parent.parent.is_dir():  # no /proc (not Linux): os.kill is all there is
        return True
    try:
        state = stat.read_text().rsplit(")", 1)[1].split()[0]
    except OSError:  # it has just gone
        return False
    return state not in ("Z", "X")


def _wait_until(condition: Callable[[], bool], seconds: float) -> bool:
    """Poll ``condition()`` every 0.1 s for up to ``seconds``; whether it came true."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.1)
    return condition()


class _Child:
    """The child batch: its stdout lines arrive on a queue, its stderr goes to a file."""

    def __init__(self, backend: str, stderr: Path) -> None:
        env = {**os.environ, "PYTHONPATH": str(Path(sclerp_qp.__file__).resolve().parents[1])}
        self.stderr_path = stderr
        self._stderr = stderr.open("w")
        self.process = subprocess.Popen(
            [sys.executable, "-c", _CHILD, backend],
            env=env,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self._stderr,
            text=True,
        )
        self.lines: queue.Queue[str | None] = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self.lines.put(line.rstrip("\n"))
        self.lines.put(None)  # end of output

    def next_line(self, seconds: float, waiting_for: str) -> str:
        """The next stdout line within ``seconds``; fails naming what was awaited."""
        try:
            line = self.lines.get(timeout=seconds)
        except queue.Empty:
            pytest.fail(f"no {waiting_for!r} from the child within {seconds:.0f} s{self.report()}")
        if line is None:
            code = self.process.wait()
            pytest.fail(f"the child exited ({code}) before {waiting_for!r}{self.report()}")
        self.seen.append(line)
        return line

    def report(self) -> str:
        """The child's output so far, for a failure message."""
        self._stderr.flush()
        tail = self.stderr_path.read_text()[-3000:]
        return f"\nstdout: {self.seen}\nstderr (tail):\n{tail}"

    def close(self, leftovers: list[int]) -> None:
        """Let the child exit (closing its stdin), else kill it and the ``leftovers`` PIDs."""
        assert self.process.stdin is not None
        try:
            self.process.stdin.close()
        except BrokenPipeError:
            pass
        try:
            self.process.wait(timeout=60)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        for pid in leftovers:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
        self._stderr.close()


@pytest.mark.slow
@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to another process needs POSIX")
@pytest.mark.parametrize("backend", ["process", "ray"])
def test_ctrl_c_stops_the_workers_and_raises_keyboard_interrupt(
    backend: str, tmp_path: Path
) -> None:
    if backend == "ray":
        pytest.importorskip("ray")
    child = _Child(backend, tmp_path / "stderr.txt")
    workers: list[int] = []
    try:
        started = child.next_line(STARTED_WITHIN[backend], "started").split()
        assert started[0] == "started", child.report()
        if started[1:] == ["unknown"]:
            os.kill(child.process.pid, signal.SIGINT)
            child.next_line(INTERRUPTED_WITHIN, "interrupted")
            pytest.skip("this Ray version does not list its actors' PIDs (ray._private.state)")
        workers = [int(pid) for pid in started[1:]]
        assert len(workers) == 2 and all(_alive(pid) for pid in workers), child.report()
        assert child.process.poll() is None, child.report()

        os.kill(child.process.pid, signal.SIGINT)
        assert child.next_line(INTERRUPTED_WITHIN, "interrupted") == "interrupted"
        # The child still runs (it waits on stdin): the batch itself ended the workers.
        assert _wait_until(lambda: not any(_alive(pid) for pid in workers), GONE_WITHIN), (
            f"workers {[p for p in workers if _alive(p)]} still run after KeyboardInterrupt"
            f"{child.report()}"
        )
        assert child.process.poll() is None, child.report()

        child.process.stdin.close()  # type: ignore[union-attr]
        assert child.process.wait(timeout=60) == INTERRUPTED_EXIT, child.report()
    finally:
        child.close(workers)
