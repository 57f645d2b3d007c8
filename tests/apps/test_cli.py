"""Tests of the ``sclerp-qp`` command: door and plan write every file; bad input exits 2."""

from __future__ import annotations

import importlib
import inspect
import json
import os
import subprocess
import sys
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from sclerp_qp import robots
from sclerp_qp.apps import cli
from sclerp_qp.apps.arguments import parse_goal
from sclerp_qp.apps.door import MOVES, run_door, seed_task
from sclerp_qp.apps.output import POSE_COLUMNS, read_csv, read_timed_csv
from sclerp_qp.apps.parser import BENCHES, build_parser
from sclerp_qp.robot.files import load_robot
from sclerp_qp.timing.path import polyline_distance

REPO = Path(__file__).resolve().parents[2]
METHODS = ("pinv", "qp")
DOOR_FILES = (
    {f"{m}/{move}.csv" for m in METHODS for move in MOVES}
    | {f"{m}/{move}_timed.csv" for m in METHODS for move in MOVES}
    | {f"{m}/{name}.png" for m in METHODS for name in ("path", "joints", "joints_timed")}
    | {"comparison.png", "summary.json"}
)
REACH = (1e-4 + 1e-9, 1e-3 + 1e-9)
"""Position (m) and orientation (rad) tolerance of 'reached' (the planner's defaults)."""


def env() -> dict[str, str]:
    return {**os.environ, "MPLBACKEND": "Agg"}


@pytest.fixture(scope="module")
def door_run(tmp_path_factory):
    """``sclerp-qp door`` in-process, once for this module."""
    out = tmp_path_factory.mktemp("door") / "out"
    return cli.main(["door", "--out", str(out)]), out


def rotation_error(R_a, R_b) -> float:
    return float(np.arccos(np.clip((np.trace(R_a.T @ R_b) - 1.0) / 2.0, -1.0, 1.0)))


def check_door_folder(out: Path) -> None:
    """Every file exists; CSVs reach the goals by FK; qp inside the limits; PNGs decode."""
    written = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    assert DOOR_FILES <= written
    arm = robots.baxter()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["generator"] == "sclerp-qp" and summary["task"] == "seed"
    rows = {(m["method"], m["move"]): m for m in summary["moves"]}
    assert set(rows) == {(m, move) for m in METHODS for move in MOVES}
    for method in METHODS:
        q_prev = np.zeros(7)
        for move, T_goal in zip(MOVES, seed_task().goals, strict=True):
            path = read_csv(out / method / f"{move}.csv")
            assert path.names == arm.names
            assert len(path.q) == rows[(method, move)]["rows"] >= 2
            np.testing.assert_allclose(path.q[0], q_prev, atol=1e-9)  # starts where the last ended
            q_prev = path.q[-1]
            T_last = arm.fk(path.q[-1])
            np.testing.assert_allclose(path.pose[-1, :3], T_last[:3, 3], atol=1e-8)
            if rows[(method, move)]["reached"]:
                assert np.linalg.norm(T_last[:3, 3] - T_goal[:3, 3]) <= REACH[0]
                assert rotation_error(T_last[:3, :3], T_goal[:3, :3]) <= REACH[1]
            if method == "qp":
                assert rows[(method, move)]["reached"]
                assert np.all(path.q >= arm.lower - 1e-9) and np.all(path.q <= arm.upper + 1e-9)
    for name in sorted(n for n in DOOR_FILES if n.endswith(".png")):
        image = mpimg.imread(out / name)
        assert image.shape[0] >= 300 and image.shape[1] >= 300, name
        assert image[..., :3].std() > 0.05, name


def test_door_in_process_writes_every_file(door_run, capsys):
    code, out = door_run
    assert code == 0
    check_door_folder(out)


def check_timed_csv(path: Path, rows: np.ndarray, arm, dt: float, v_scale=1.0, a_scale=1.0):
    """A timed CSV as a user checks it: uniform t from 0, at rest at both ends on the path's
    first and last rows, the limits kept by finite differences, on the polyline of rows."""
    names, t, q, qd, _ = read_timed_csv(path)
    assert names == arm.names
    steps = np.diff(t)
    np.testing.assert_allclose(steps[:-1], dt, atol=1e-9)
    assert 0.0 < steps[-1] <= dt + 1e-9
    np.testing.assert_allclose(q[[0, -1]], rows[[0, -1]], atol=1e-9)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-9)
    uniform = q if abs(steps[-1] - dt) < 1e-9 else q[:-1]
    v = np.abs(np.diff(uniform, axis=0) / dt) / (v_scale * arm.velocity_limits)
    a = np.abs(np.diff(uniform, 2, axis=0) / dt**2) / (a_scale * arm.acceleration_limits)
    assert v.max() <= 1.01 and a.max() <= 1.05
    assert polyline_distance(q, rows).max() <= 2e-3 + 1e-8
    return t, q


def test_door_writes_timed_trajectories(door_run):
    _, out = door_run
    arm = robots.baxter()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["timing"]["library"] == "toppra" and summary["timing"]["dt_s"] == 0.01
    for row in summary["moves"]:
        rows = read_csv(out / row["csv"]).q
        assert row["timed_csv"] == f"{row['method']}/{row['move']}_timed.csv"
        t, _ = check_timed_csv(out / row["timed_csv"], rows, arm, 0.01)
        assert t[0] == 0.0 and t[-1] == pytest.approx(row["duration"], abs=1e-9)
        # pinv's rows leave the joint limits: timed, but the trajectory says so.
        if row["method"] == "pinv":
            assert "outside the joint limits" in row["timing_warning"]
        else:
            assert row["timing_warning"] == ""
    total = sum(r["duration"] for r in summary["moves"] if r["method"] == "qp")
    assert summary["timing"]["methods"]["qp"]["duration_s"] == pytest.approx(total)


@pytest.mark.slow
@pytest.mark.usefixtures("quick_figures")
def test_door_table_lists_every_method_and_move(tmp_path, capsys):
    """The table on stdout: one line per method and move; progress on stderr."""
    out = tmp_path / "qp-only"
    assert cli.main(["door", "--method", "qp", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    lines = [ln.split() for ln in captured.out.splitlines()]
    table = [ln for ln in lines if ln and ln[0] == "qp"]
    assert [ln[1] for ln in table] == list(MOVES)
    assert all(ln[3] == "yes" for ln in table)
    assert "time s" in captured.out
    summary = json.loads((out / "summary.json").read_text())
    durations = [m["duration"] for m in summary["moves"]]
    assert [float(ln[11]) for ln in table] == pytest.approx(durations, abs=1e-3)
    assert "planning the seed door task with qp" in captured.err
    assert "hand-to-handle gap" in captured.out
    assert not (out / "pinv").exists() and not (out / "comparison.png").exists()


@pytest.mark.slow
def test_door_as_a_subprocess_writes_every_file(tmp_path):
    out = tmp_path / "sub"
    done = subprocess.run(
        [sys.executable, "-m", "sclerp_qp.apps.cli", "door", "--out", str(out)],
        capture_output=True,
        text=True,
        env=env(),
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    check_door_folder(out)


SCREW_ARM = {
    "axes": [[0, 0, 1], [0, 0, 1], [0, 0, 1]],
    "points": [[0, 0, 0], [0.4, 0, 0], [0.7, 0, 0]],
    "home": [[1, 0, 0, 0.9], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
    "lower": [-2.5, -2.5, -2.5],
    "upper": [2.5, 2.5, 2.5],
    "names": ["a", "b", "c"],
}
"""A planar 3R arm as a screw description (the from_screws keywords)."""


def planar_goal(q) -> str:
    """The pose x,y,z,qw,qx,qy,qz of SCREW_ARM at joint values q (planar forward kinematics)."""
    a, b, c = np.cumsum(q)
    x = 0.4 * np.cos(a) + 0.3 * np.cos(b) + 0.2 * np.cos(c)
    y = 0.4 * np.sin(a) + 0.3 * np.sin(b) + 0.2 * np.sin(c)
    return f"{x},{y},0,{np.cos(c / 2)},0,0,{np.sin(c / 2)}"


@pytest.mark.usefixtures("quick_figures")
@pytest.mark.parametrize("suffix", [".json", pytest.param(".toml", marks=pytest.mark.slow)])
def test_plan_with_a_screw_description_file(tmp_path, suffix, capsys):
    if suffix == ".toml" and sys.version_info < (3, 11):
        pytest.skip("TOML needs tomllib (Python 3.11+)")
    path = tmp_path / f"arm{suffix}"
    if suffix == ".json":
        path.write_text(json.dumps(SCREW_ARM))
    else:
        path.write_text("\n".join(f"{k} = {json.dumps(v)}" for k, v in SCREW_ARM.items()))
    goals = [(0.3, 0.4, 0.2), (0.6, -0.2, 0.5)]
    out = tmp_path / "out"
    argv = ["plan", "--robot", str(path), "--start", "0,0.1,0.1", "--out", str(out)]
    for q in goals:
        argv += [f"--goal={planar_goal(q)}"]
    assert cli.main(argv) == 0
    arm = load_robot(str(path))
    for method in METHODS:
        for k in (1, 2):
            csv = read_csv(out / method / f"goal{k}.csv")
            assert csv.names == ("a", "b", "c")
            assert tuple(csv.pose.shape[1:]) == (len(POSE_COLUMNS),)
        last = read_csv(out / "qp" / "goal2.csv").q[-1]
        np.testing.assert_allclose(
            arm.fk(last)[:2, 3], [float(v) for v in planar_goal(goals[1]).split(",")[:2]], atol=2e-4
        )
    assert (out / "comparison.png").is_file() and (out / "summary.json").is_file()
    assert "goal2" in capsys.readouterr().out


@pytest.mark.usefixtures("quick_figures")
def test_plan_times_one_trajectory_through_its_goals(tmp_path, capsys):
    """Two goals: the second move's timed CSV continues the first's clock; scales apply."""
    out = tmp_path / "plan"
    goals = ["--goal", "0.45,0.35,0.2,0,1,0,0", "--goal", "0.5,0.1,0.22,0,1,0,0"]
    argv = [*PLAN, *goals, "--method", "qp", "--out", str(out), "--dt", "0.005"]
    assert cli.main([*argv, "--velocity-scale", "0.5", "--acceleration-scale", "0.5"]) == 0
    arm = robots.scara()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["timing"]["through_moves"] is True
    assert summary["timing"]["velocity_scale"] == 0.5
    ends = []
    for row in summary["moves"]:
        _, t, q, qd, _ = read_timed_csv(out / row["timed_csv"])
        rows = read_csv(out / row["csv"]).q
        np.testing.assert_allclose(q[[0, -1]], rows[[0, -1]], atol=2e-3)
        v = np.abs(np.diff(q[:-1], axis=0) / 0.005) / (0.5 * arm.velocity_limits)
        assert v.max() <= 1.01
        assert t[0] == pytest.approx(row["t_start"]) and t[-1] - t[0] == pytest.approx(
            row["duration"]
        )
        ends.append((t[0], t[-1], qd[0], qd[-1]))
    assert ends[0][0] == 0.0 and ends[1][0] == pytest.approx(ends[0][1])
    np.testing.assert_allclose(ends[0][2], 0.0, atol=1e-9)
    np.testing.assert_allclose(ends[1][3], 0.0, atol=1e-9)
    assert (out / "qp" / "joints_timed.png").is_file()


@pytest.mark.slow
@pytest.mark.usefixtures("quick_figures")
def test_plan_with_a_model_file(tmp_path):
    out = tmp_path / "mjcf"
    goal = "0.5,0.5,0.4,1,0,0,0"
    argv = ["plan", "--robot", str(REPO / "scenes" / "baxter.xml"), "--ee", "ee"]
    argv += ["--start", "0,0,0,0.5,0,0.5,0", "--goal", goal, "--method", "qp", "--out", str(out)]
    assert cli.main(argv) == 0
    csv = read_csv(out / "qp" / "goal1.csv")
    T = robots.baxter().fk(csv.q[-1])
    np.testing.assert_allclose(T[:3, 3], [0.5, 0.5, 0.4], atol=2e-4)


def test_goal_parsing_normalises_a_nearly_unit_quaternion():
    T = parse_goal("0.1,0.2,0.3,0.7071,0,0,0.7071")
    np.testing.assert_allclose(T[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-9)
    np.testing.assert_allclose(T[:3, 3], [0.1, 0.2, 0.3])


def bad(argv, capsys) -> str:
    """Run argv; it must exit 2 with one line on stderr and no traceback; return that line."""
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


PLAN = ["plan", "--robot", "scara", "--start", "0,0,0.1,0"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            [*PLAN, "--goal", "0.5,0,0.3,1,0,0"],
            "--goal 1 must be 7 numbers x,y,z,qw,qx,qy,qz, got 6",
        ),
        ([*PLAN, "--goal", "0.5,0,0.3,1,0,0,x"], "--goal 1 must be comma-separated numbers"),
        ([*PLAN, "--goal", "0.5,0,0.3,2,0,0,0"], "has norm 2; give a unit quaternion"),
        ([*PLAN, "--goal", "0.5,0,0.3,0,0,0,0"], "has norm 0"),
        (
            [*PLAN, "--goal", "0.5,0,0.3,1,0,0,0", "--obstacle", "cube:1,2,3"],
            "unknown --obstacle 1 kind 'cube'; valid choices: box, capsule, sphere",
        ),
        (
            [*PLAN, "--goal", "0.5,0,0.3,1,0,0,0", "--obstacle", "sphere:1,2,3"],
            "--obstacle 1 must be sphere:x,y,z,r (4 numbers), got 3",
        ),
        (
            [*PLAN, "--goal", "0.5,0,0.3,1,0,0,0", "--obstacle", "sphere:1,2,3,-0.1"],
            "Sphere radius must be a positive finite number",
        ),
        (
            [*PLAN, "--goal", "0.5,0,0.3,1,0,0,0", "--obstacle", "box:1,2,3,0.1,0,0.1"],
            "half",
        ),
        (
            ["plan", "--robot", "nosuch", "--start", "0", "--goal", "0,0,0,1,0,0,0"],
            "unknown robot 'nosuch'; valid choices: baxter, panda, scara, ur5e; or give a robot",
        ),
        (
            ["plan", "--robot", "missing.json", "--start", "0", "--goal", "0,0,0,1,0,0,0"],
            "robot file 'missing.json' does not exist",
        ),
        (
            ["plan", "--robot", "arm.yaml", "--start", "0", "--goal", "0,0,0,1,0,0,0"],
            "unknown format '.yaml'; valid: .json, .toml, .xml, .mjcf, .urdf",
        ),
        (
            ["plan", "--robot", str(REPO / "scenes" / "baxter.xml"), "--start", "0", "--goal=0"],
            "--ee SITE is required with the model file",
        ),
        (
            ["plan", "--robot", "scara", "--start", "0,0", "--goal", "0,0,0,1,0,0,0"],
            "4 joint values",
        ),
        (["door", "--task", "seed", "--door-angle", "30"], "--door-angle applies to --task hinge"),
        (["door", "--task", "hinge", "--door-angle", "120"], "outside the hinge's range [0, 90]"),
        (["door", "--method", "rrt"], "argument --method: invalid choice: 'rrt'"),
        (
            ["door", "--velocity-scale", "1.5"],
            "velocity_scale (--velocity-scale) must be in [1e-06, 1]",
        ),
        (
            [*PLAN, "--goal", "0.5,0,0.3,1,0,0,0", "--acceleration-scale", "0"],
            "acceleration_scale (--acceleration-scale) must be in [1e-06, 1]",
        ),
        (["door", "--dt", "-0.01"], "dt (--dt) must be a positive number of seconds"),
        (["plan", "--robot", "scara"], "the following arguments are required: --start, --goal"),
        (["bench", "timing", "--cases", "0"], "argument --cases: must be >= 1, got 0"),
        (["bench", "reach", "--cases", "-3"], "argument --cases: must be >= 1, got -3"),
        (["bench", "plan", "--cases", "many"], "argument --cases: must be a positive integer"),
        (
            [*PLAN, "--goal", "0.5,0,0.3,1,0,0,0", "--max-deviation", "0.01"],
            "argument --max-deviation: must be two positive numbers M,RAD (metres, radians)",
        ),
        (
            [*PLAN, "--goal", "0.5,0,0.3,1,0,0,0", "--max-deviation", "1e-6,0.1"],
            "--max-deviation: max_deviation 1e-06 m is below position_tolerance = 0.0001",
        ),
        (
            [
                *PLAN,
                "--goal=0.5,0,0.3,1,0,0,0",
                "--obstacle=sphere:2,2,2,0.1",
                "--safety-margin=0.06",
            ],
            "--safety-margin: safety_margin must be in [0, 0.05] (m), got 0.06",
        ),
    ],
)
def test_bad_input_exits_2_with_one_line(argv, message, capsys):
    line = bad(argv, capsys)
    assert line.startswith("sclerp-qp")
    assert message in line


def test_bad_screw_files(tmp_path, capsys):
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    assert "broken.json is not valid json" in bad(
        ["plan", "--robot", str(broken), "--start", "0", "--goal", "0,0,0,1,0,0,0"], capsys
    )
    extra = tmp_path / "extra.json"
    extra.write_text(json.dumps({**SCREW_ARM, "colour": "red"}))
    line = bad(
        ["plan", "--robot", str(extra), "--start", "0,0,0", "--goal", "0,0,0,1,0,0,0"], capsys
    )
    assert "unknown key in extra.json 'colour'; valid choices: acceleration_limits, axes" in line
    lacking = tmp_path / "lacking.json"
    lacking.write_text(json.dumps({k: v for k, v in SCREW_ARM.items() if k != "home"}))
    line = bad(
        ["plan", "--robot", str(lacking), "--start", "0,0,0", "--goal", "0,0,0,1,0,0,0"], capsys
    )
    assert "lacking.json lacks the key(s) home" in line


@pytest.mark.usefixtures("quick_figures")
def test_output_folder_errors(tmp_path, capsys):
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    goal = ["--goal", "0.45,0.35,0.2,0,1,0,0"]
    assert "cannot be written" in bad([*PLAN, *goal, "--out", str(a_file / "sub")], capsys)
    assert "is a file, not a folder" in bad([*PLAN, *goal, "--out", str(a_file)], capsys)
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "keep.txt").write_text("mine")
    line = bad([*PLAN, *goal, "--out", str(foreign)], capsys)
    assert "is not empty and holds no earlier sclerp-qp output; pass --force" in line
    assert cli.main([*PLAN, *goal, "--method", "qp", "--out", str(foreign), "--force"]) == 0
    assert (foreign / "keep.txt").read_text() == "mine" and (foreign / "qp" / "goal1.csv").is_file()


@pytest.mark.slow
def test_bad_input_as_a_subprocess(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "sclerp_qp.apps.cli", *PLAN, "--goal", "1,2,3"],
        capture_output=True,
        text=True,
        env=env(),
        timeout=120,
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "sclerp-qp: error: --goal 1 must be 7 numbers x,y,z,qw,qx,qy,qz, got 3: '1,2,3'"
    ]


def test_help_states_the_folder_and_quaternion_policies(capsys):
    for sub in ("door", "plan"):
        with pytest.raises(SystemExit):
            cli.main([sub, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        assert "refused unless --force" in text and "interrupted run" in text
        assert "summary.json last" in text
    with pytest.raises(SystemExit):
        cli.main(["plan", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "normalised, any other is refused" in text and ".toml" in text


@pytest.mark.slow
@pytest.mark.usefixtures("quick_figures")
def test_plan_with_an_obstacle_keeps_clear(tmp_path, capsys):
    from sclerp_qp.apps.obstacle_scene import BALL, Q_GOAL, Q_START
    from sclerp_qp.geometry.dualquat import quat_from_matrix
    from sclerp_qp.ik.collision import ObstacleAvoidance
    from sclerp_qp.robot.obstacles import Sphere

    arm = load_robot("baxter")
    T = arm.fk(np.array(Q_GOAL))
    goal = ",".join(f"{v:.12f}" for v in [*T[:3, 3], *quat_from_matrix(T[:3, :3])])
    ball = f"sphere:{','.join(str(v) for v in BALL.center)},{BALL.radius}"
    start = ",".join(str(v) for v in Q_START)
    out = tmp_path / "out"
    argv = ["plan", "--robot", "baxter", f"--start={start}", f"--goal={goal}", "--obstacle", ball]
    assert cli.main([*argv, "--method", "qp", "--out", str(out)]) == 0
    rows = read_csv(out / "qp" / "goal1.csv").q
    clearance = ObstacleAvoidance(arm, [Sphere(BALL.center, BALL.radius)], 0.01).path_clearance(
        rows
    )
    assert clearance.minimum.distance >= 0.01 - 1e-4
    np.testing.assert_allclose(arm.fk(rows[-1])[:3, 3], T[:3, 3], atol=2e-4)


@pytest.mark.usefixtures("quick_figures")
def test_view_plays_the_timed_motion_at_its_real_speed(tmp_path, monkeypatch, capsys):
    from sclerp_qp.apps import render

    played = []
    monkeypatch.setattr(render, "view", lambda model, qpos, seconds: played.append((qpos, seconds)))
    out = tmp_path / "plan"
    argv = [*PLAN, "--goal", "0.45,0.35,0.2,0,1,0,0", "--method", "qp", "--view", "--out", str(out)]
    assert cli.main(argv) == 0
    ((qpos, seconds),) = played
    summary = json.loads((out / "summary.json").read_text())
    assert seconds == pytest.approx(summary["timing"]["methods"]["qp"]["duration_s"])
    assert len(qpos) == pytest.approx(seconds / render.GIF_FRAME_SECONDS + 1, abs=1.0)


def test_every_command_writes_into_the_ignored_out_folder_by_default():
    """A run in a fresh clone leaves the checkout clean: results/ only when named."""
    assert "out/" in (REPO / ".gitignore").read_text().splitlines()
    parser = build_parser()
    defaults = {
        "door": parser.parse_args(["door"]).out,
        "plan": parser.parse_args([*PLAN, "--goal", "0,0,0,1,0,0,0"]).out,
    }
    for name in BENCHES:
        defaults[f"bench {name}"] = parser.parse_args(["bench", name]).out
    assert defaults == {
        "door": "out/door",
        "plan": "out/plan",
        **{k: "out" for k in defaults if k.startswith("bench")},
    }
    runs = [run_door] + [importlib.import_module(f"sclerp_qp.apps.bench.{n}").run for n in BENCHES]
    assert [inspect.signature(r).parameters["out_dir"].default for r in runs] == [
        "out/door",
        *["out"] * len(BENCHES),
    ]


def test_plan_beyond_max_deviation_exits_1_naming_the_status(tmp_path, capsys):
    from sclerp_qp.geometry.dualquat import quat_from_matrix

    arm = robots.scara()
    T = arm.fk(np.array([0.7, -0.1, 0.15, 0.5]))
    goal = ",".join(f"{v:.12f}" for v in [*T[:3, 3], *quat_from_matrix(T[:3, :3])])
    argv = ["plan", "--robot", "scara", "--start", "0.3,0.5,0.1,0.2", "--goal", goal]
    argv += ["--method", "pinv", "--out", str(tmp_path / "out")]
    assert cli.main(argv) == 0, capsys.readouterr().err
    assert cli.main([*argv, "--max-deviation", "0.0001,0.001"]) == 1
    err = capsys.readouterr().err
    assert "pinv/goal1 failed (deviation_exceeded)" in err
    assert "beyond max_deviation = (0.10 mm, 0.001 rad)" in err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert "deviation_exceeded" in json.dumps(summary)
