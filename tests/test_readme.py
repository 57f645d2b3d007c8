"""The README's Python API block runs as written and does what it says."""

from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def _block(heading: str) -> str:
    text = README.read_text()
    section = text[text.index(heading) :]
    start = section.index("```python") + len("```python")
    return section[start : section.index("```", start)]


def test_api_in_ten_lines_runs():
    code = _block("## The Python API in ten lines")
    assert len([line for line in code.splitlines() if line.strip()]) <= 10
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)
    res, segs, robot = scope["res"], scope["segs"], scope["robot"]
    assert res.success
    assert len(segs) == 2 and all(s.success for s in segs)
    assert (segs[1].q[0] == segs[0].q[-1]).all()
    assert abs(robot.fk(res.q[-1])[:3, 3] - scope["T_goal"][:3, 3]).max() <= 1e-4


def test_timing_block_runs():
    import numpy as np

    scope: dict = {}
    exec(compile(_block("## Timing"), "README.md", "exec"), scope)
    traj, seq, robot = scope["traj"], scope["seq"], scope["robot"]
    t, q = scope["t"], scope["q"]
    assert t[0] == 0.0 and abs(t[-1] - traj.duration) < 1e-12
    assert 1.0 - 1e-3 <= traj.optimality_ratio <= 2.0 and traj.warning == ""
    dq = np.diff(q[:-1], axis=0) / 1e-3
    assert (np.abs(dq) <= 1.01 * robot.velocity_limits).all()
    assert (seq.velocity_limits == 0.5 * robot.velocity_limits).all()
    assert seq.duration > traj.duration


@pytest.mark.slow
def test_planning_many_paths_runs_and_equals_planning_one_by_one():
    code = _block("## Planning many paths").replace('backend="process"', 'backend="serial"')
    scope: dict = {"__name__": "__main__"}
    exec(compile(code, "README.md", "exec"), scope)
    import sclerp_qp as sq

    robot, jobs, results = scope["robot"], scope["jobs"], scope["results"]
    assert len(results) == len(jobs) == 9 and len(results[-1]) == 2
    for (q, T), res in zip(jobs[:-1], results[:-1], strict=True):
        assert (res.q == sq.plan(robot, q, T).q).all()


def test_mink_tasks_and_limits_block_runs():
    import numpy as np

    import sclerp_qp as sq

    code = _block("### Your own mink tasks and limits")
    assert len([line for line in code.splitlines() if line.strip()]) <= 10
    scope: dict = {"np": np, "sq": sq}
    exec(compile(code, "README.md", "exec"), scope)
    res, robot, q0 = scope["res"], scope["robot"], scope["q0"]
    assert res.success
    assert np.abs(np.diff(res.q[:, 3])).max() <= 0.003 + 1e-9
    assert abs(robot.fk(res.q[-1])[:3, 3] - robot.fk(q0 + 0.3)[:3, 3]).max() <= 1e-4
