"""Every Python block of the README runs as written (each in a fresh namespace, in a folder that
has the repository's scenes/) and does what it says; the regeneration commands name the committed
folders."""

from __future__ import annotations

import argparse
import re
import shlex
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.apps.parser import build_parser

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def _blocks() -> dict[str, str]:
    """Each ```python block, named by the heading above it (a number added if one repeats)."""
    text = README.read_text()
    blocks: dict[str, str] = {}
    for match in re.finditer(r"^```python\n(.*?)^```", text, re.S | re.M):
        heading = re.findall(r"^#+ (.+)$", text[: match.start()], re.M)[-1]
        name, k = heading, 2
        while name in blocks:
            name, k = f"{heading} ({k})", k + 1
        blocks[name] = match.group(1)
    return blocks


BLOCKS = _blocks()


def _door(scope: dict) -> None:
    report = scope["report"]
    assert [str(r.status) for r in report.results["qp"]] == ["reached"] * 3
    assert report.max_gap("qp") <= 1e-3  # the hinged door: the hand stays on the handle
    assert Path(report.out_dir) == Path("out/door-hinge")  # not the committed results/
    assert (Path(report.out_dir) / "summary.json").is_file()


def _api(scope: dict) -> None:
    res, segs, robot = scope["res"], scope["segs"], scope["robot"]
    assert res.success
    assert len(segs) == 2 and all(s.success for s in segs)
    assert (segs[1].q[0] == segs[0].q[-1]).all()
    assert abs(robot.fk(res.q[-1])[:3, 3] - scope["T_goal"][:3, 3]).max() <= 1e-4


def _mink(scope: dict) -> None:
    res, robot, q0 = scope["res"], scope["robot"], scope["q0"]
    assert res.success
    assert np.abs(np.diff(res.q[:, 3])).max() <= 0.003 + 1e-9
    assert abs(robot.fk(res.q[-1])[:3, 3] - robot.fk(q0 + 0.3)[:3, 3]).max() <= 1e-4


def _timing(scope: dict) -> None:
    traj, seq, robot = scope["traj"], scope["seq"], scope["robot"]
    t, q = scope["t"], scope["q"]
    assert t[0] == 0.0 and abs(t[-1] - traj.duration) < 1e-12
    assert 1.0 - 1e-3 <= traj.optimality_ratio <= 2.0 and traj.warning == ""
    dq = np.diff(q[:-1], axis=0) / 1e-3
    assert (np.abs(dq) <= 1.01 * robot.velocity_limits).all()
    assert (seq.velocity_limits == 0.5 * robot.velocity_limits).all()
    assert seq.duration > traj.duration


def _sclerp(scope: dict) -> None:
    T_start, T_goal, Ts = scope["T_start"], scope["T_goal"], scope["Ts"]
    np.testing.assert_allclose(Ts[0], T_start, atol=1e-12)
    np.testing.assert_allclose(Ts[-1], T_goal, atol=1e-12)
    np.testing.assert_allclose(scope["motion"].at(np.array([0.3]))[0], scope["T"], atol=1e-12)


def _robots(scope: dict) -> None:
    mine, planar, door = scope["mine"], scope["planar"], scope["door"]
    assert mine.names == ("turn", "lift") and mine.joint_types == ("revolute", "prismatic")
    T = mine.fk([np.pi / 2, 0.1])  # the hand turned a quarter about z and lifted 0.1 m
    np.testing.assert_allclose(T[:3, 3], [0.0, 0.5, 0.4], atol=1e-12)
    np.testing.assert_allclose(planar.fk(np.zeros(2))[:3, 3], [0.4, 0.0, 0.3], atol=1e-4)
    assert door.n == 7 and "door_hinge" not in door.names


def _obstacles(scope: dict) -> None:
    res = scope["res"]
    assert res.status is sq.Status.REACHED and res.success
    assert res.min_clearance >= 0.01 - 1e-4 and round(res.min_clearance, 3) == 0.012
    assert res.closest_pair == ("w0_geom", "obstacle0")


def _many(scope: dict) -> None:
    robot, jobs, results = scope["robot"], scope["jobs"], scope["results"]
    assert len(results) == len(jobs) == 9 and len(results[-1]) == 2
    for (q, T), res in zip(jobs[:-1], results[:-1], strict=True):
        assert (res.q == sq.plan(robot, q, T).q).all()


def _cartesian(scope: dict) -> None:
    from sclerp_qp.planning.cartesian.validity import path_validity

    res, robot, problem = scope["res"], scope["robot"], scope["problem"]
    assert res.success and res.failure is None
    assert res.position_errors.max() <= 1e-4 and res.mjac < np.radians(7.0)
    assert path_validity(robot, res.waypoint_q, problem.poses, problem.obstacles).valid
    assert scope["traj"].duration > 0.0


CHECKS: dict[str, tuple[Callable[[dict], None], bool]] = {
    "The door task": (_door, True),
    "The Python API in ten lines": (_api, False),
    "Your own mink tasks and limits": (_mink, False),
    "Timing": (_timing, False),
    "ScLERP": (_sclerp, False),
    "Robots": (_robots, False),
    "Obstacles": (_obstacles, False),
    "Whole Cartesian paths": (_cartesian, False),
    "Planning many paths": (_many, True),
}
"""What each block must have done, and whether it is slow (seconds of planning or a pool)."""


def test_every_block_has_a_check():
    assert set(BLOCKS) == set(CHECKS)


@pytest.mark.parametrize(
    "heading",
    [pytest.param(h, marks=pytest.mark.slow) if CHECKS[h][1] else h for h in CHECKS],
)
def test_block_runs_as_written(heading, monkeypatch, tmp_path):
    (tmp_path / "scenes").symlink_to(ROOT / "scenes")  # the README's paths are the repository's
    monkeypatch.chdir(tmp_path)  # and what a block writes goes here
    scope: dict = {"__name__": "__main__"}
    exec(compile(BLOCKS[heading], f"README.md: {heading}", "exec"), scope)
    CHECKS[heading][0](scope)


def test_the_api_block_is_ten_lines():
    code = BLOCKS["The Python API in ten lines"]
    assert len([line for line in code.splitlines() if line.strip()]) <= 10


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_the_regeneration_commands_name_the_committed_folders():
    text = README.read_text()
    start = text.index("Everything committed under `results/` is regenerated")
    block = text[start:].split("\n\n", 2)[1]
    loop = re.search(
        r"for e in ([\w ]+); do\s+python examples/\$e\.py results/examples/\$e; done", block
    )
    examples = {f"{name}.py" for name in loop.group(1).split()}
    commands, benches = set(), set()
    for line in re.split(r"&&|\n", block.replace(loop.group(0), "")):
        argv = [a for a in shlex.split(line) if not a.startswith("MUJOCO_GL=")]
        if not argv:
            continue
        if argv[0] == "python":
            assert argv[2].startswith("results/"), argv
            examples.add(Path(argv[1]).name)
            continue
        assert argv[0] == "sclerp-qp" and argv[argv.index("--out") + 1].startswith("results")
        commands.add(argv[1])
        if argv[1] == "bench":
            benches.add(argv[2])
    assert examples == {p.name for p in (ROOT / "examples").glob("*.py")}
    assert commands == {"door", "bench"}
    assert benches == set(_subcommands(_subcommands(build_parser())["bench"]))
