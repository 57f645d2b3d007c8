"""The process pool on loky: scripts without a main guard, and a pool that later batches reuse."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import sclerp_qp
from sclerp_qp.planning import backends


def _pid(context: object, job: int) -> int:
    return os.getpid()


def _lost(context: object, job: int, exc: BaseException) -> str:
    return f"lost: {type(exc).__name__}"


@pytest.mark.slow
def test_a_second_batch_runs_on_the_workers_of_the_first() -> None:
    first = set(backends.map_jobs(_pid, None, list(range(6)), _lost, "process", 2))
    second = set(backends.map_jobs(_pid, None, list(range(6)), _lost, "process", 2))
    assert os.getpid() not in first and 1 <= len(first) <= 2
    assert second <= first  # no worker was started for the second batch


@pytest.mark.slow
def test_shutdown_pool_ends_the_workers() -> None:
    first = set(backends.map_jobs(_pid, None, [0, 1], _lost, "process", 1))
    backends.shutdown_pool()
    second = set(backends.map_jobs(_pid, None, [0, 1], _lost, "process", 1))
    assert first.isdisjoint(second)


_SCRIPT = """
import numpy as np
import sclerp_qp as sq

print("body", flush=True)
arm = sq.robots.get("panda")
q = (arm.lower + arm.upper) / 2
jobs = [(q, arm.fk(q + d)) for d in (0.05, 0.1, 0.15)]
serial = sq.plan_many(arm, jobs, backend="serial")
pool = sq.plan_many(arm, jobs, backend="process", workers=2)
print("statuses", *[str(r.status) for r in pool])
print("identical", all(np.array_equal(a.q, b.q) and a.message == b.message
                       for a, b in zip(serial, pool)))
"""


@pytest.mark.slow
@pytest.mark.parametrize("how", ["file", "stdin"])
def test_a_script_without_a_main_guard_plans_on_the_process_pool(how: str, tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(Path(sclerp_qp.__file__).resolve().parents[1])}
    script = tmp_path / "batch.py"
    script.write_text(_SCRIPT)
    args, stdin = (
        ([sys.executable, str(script)], None) if how == "file" else ([sys.executable, "-"], _SCRIPT)
    )
    done = subprocess.run(
        args, input=stdin, capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600
    )
    assert done.returncode == 0, done.stderr[-3000:]
    lines = done.stdout.splitlines()
    assert lines.count("body") == 1, done.stdout  # the workers do not rerun the script
    assert "statuses reached reached reached" in lines and "identical True" in lines, done.stdout
    assert "Traceback" not in done.stderr, done.stderr[-3000:]
