"""The command line as a user meets it: bad input, exit codes, options, outputs, reruns."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sclerp_qp.apps import cli
from sclerp_qp.apps.arguments import attach_negative_values, parse_goal, parse_start
from sclerp_qp.apps.output import read_csv
from sclerp_qp.apps.parser import build_parser
from sclerp_qp.apps.stage import stage

pytestmark = pytest.mark.usefixtures("quick_figures")

SCARA = ["plan", "--robot", "scara", "--start", "0,0,0.1,0"]
REACHABLE = "0.45,0.35,0.2,0,1,0,0"
UNREACHABLE = "0.5,0,0.3,1,0,0,0"
"""The quill would have to leave its limits (50 mm short)."""
ARM = {
    "axes": [[0, 0, 1], [0, 0, 1]],
    "points": [[0, 0, 0], [0.4, 0, 0]],
    "home": [[1, 0, 0, 0.7], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
    "lower": [-2.0, -2.0],
    "upper": [2.0, 2.0],
}


def run(argv, capsys) -> tuple[int, str, str]:
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def one_line_error(argv, capsys) -> str:
    code, _, err = run(argv, capsys)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, err
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# --- bad input --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (json.dumps({**ARM, "link_radius": "0.04"}), "link_radius must be a number (m)"),
        (json.dumps({**ARM, "link_radius": [0.04]}), "link_radius must be a number (m)"),
        (json.dumps({**ARM, "model_name": 123}), "model_name must be a non-empty string"),
        (json.dumps(ARM).replace("0.7", "1" + "0" * 400), "an integer too large"),
        (b'{"axes": "\xff"}', "arm.json is not UTF-8 text"),
        (
            json.dumps({**ARM, "lower": [-1.7e308] * 2, "upper": [1.7e308] * 2}),
            "lower must be finite joint limits of magnitude at most",
        ),
    ],
)
def test_a_bad_robot_file_is_one_line_and_exit_2(tmp_path, capsys, content, message):
    path = tmp_path / "arm.json"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    argv = ["plan", "--robot", str(path), "--start", "0,0", "--goal", REACHABLE]
    line = one_line_error([*argv, "--out", str(tmp_path / "out")], capsys)
    assert line.startswith("sclerp-qp: error: ") and message in line
    assert not (tmp_path / "out").exists()


def test_a_mujoco_compile_error_is_one_line(tmp_path, capsys):
    model = tmp_path / "arm.xml"
    model.write_text("<mujoco><worldbody><geom size='x'/></worldbody></mujoco>")
    argv = ["plan", "--robot", str(model), "--ee", "ee", "--start", "0", "--goal", REACHABLE]
    line = one_line_error(argv, capsys)
    assert "bad format in attribute 'size'" in line and "Element 'geom'" in line


def test_a_negative_first_number_is_accepted():
    start, goal = "-0.1,0,0.1,0", "-0.05,0.5,0.2,0,1,0,0"
    pairs = [("--start", start), ("--goal", goal)]
    attached = ["plan", "--robot", "scara", *(f"{k}={v}" for k, v in pairs)]
    separate = ["plan", "--robot", "scara", *(t for p in pairs for t in p)]
    for argv in (attached, separate):
        args = build_parser().parse_args(attach_negative_values(argv))
        assert (args.start, args.goal) == (start, [goal])
        np.testing.assert_array_equal(parse_start(args.start, 4), [-0.1, 0, 0.1, 0])
        np.testing.assert_allclose(parse_goal(args.goal[0])[:3, 3], [-0.05, 0.5, 0.2])


# --- exit status ------------------------------------------------------------------------------


def test_exit_1_when_qp_fails_naming_the_move(tmp_path, capsys):
    argv = [*SCARA, "--goal", REACHABLE, "--goal", UNREACHABLE, "--method", "qp"]
    code, out, err = run([*argv, "--out", str(tmp_path / "out")], capsys)
    assert code == 1
    assert "sclerp-qp: qp/goal2 failed (unreachable): no configuration inside the limits" in err
    assert "qp/goal1 failed" not in err
    assert "no configuration inside the limits that reaches the goal" in out  # the message column
    assert (tmp_path / "out" / "summary.json").is_file()


@pytest.mark.slow
def test_pinv_breaking_the_limits_beside_qp_is_no_failure(tmp_path, capsys):
    argv = ["plan", "--robot", "scara", "--start=-0.1,0,0.1,0", "--goal", REACHABLE]
    code, out, err = run([*argv, "--out", str(tmp_path / "both")], capsys)
    summary = json.loads((tmp_path / "both" / "summary.json").read_text())
    status = {m["method"]: m["status"] for m in summary["moves"]}
    assert status["qp"] == "reached" and status["pinv"] in ("joint_limits_violated", "diverged")
    assert code == 0 and "failed" not in err
    assert "diverged" in out or "leaves its limits" in out  # pinv's message is in the table
    code, _, err = run([*argv, "--method", "pinv", "--out", str(tmp_path / "pinv")], capsys)
    assert code == 1 and f"sclerp-qp: pinv/goal1 failed ({status['pinv']})" in err


# --- planner options --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("option", "message"),
    [
        (["--max-step", "0"], "argument --max-step: must be a positive number, got '0'"),
        (["--max-step", "inf"], "argument --max-step: must be a positive number"),
        (["--position-tolerance", "nan"], "argument --position-tolerance: must be a positive"),
        (["--orientation-tolerance", "-1"], "argument --orientation-tolerance: must be a posit"),
        (["--ik-samples", "-1"], "argument --ik-samples: must be a whole number >= 0, got '-1'"),
        (["--ik-samples", "5000"], r"--ik-samples: ik_samples must be an integer in [0, 1000]"),
        (["--position-tolerance", "1e-300"], "position_tolerance must be at least 1e-10 m"),
        (["--dt", "1e-9"], "dt (--dt) must be at least 0.0001 s"),
        (["--seed", "-1"], "argument --seed: must be a whole number >= 0, got '-1'"),
        (["--seed", "1.5"], "argument --seed: must be a whole number >= 0"),
        (["--solver", "nosuch"], "--solver: unknown QP solver 'nosuch'; valid choices: "),
    ],
)
def test_a_bad_planner_option_is_refused_before_planning(tmp_path, capsys, option, message):
    for sub in (["door"], [*SCARA, "--goal", REACHABLE]):
        line = one_line_error([*sub, *option, "--out", str(tmp_path / "out")], capsys)
        assert message in line
        assert not (tmp_path / "out").exists()


def test_planner_options_reach_the_planner(tmp_path, capsys):
    out = tmp_path / "out"
    argv = [*SCARA, "--goal", REACHABLE, "--method", "qp", "--max-step", "0.02", "--out", str(out)]
    code, _, err = run(argv, capsys)
    assert code == 0, err
    q = read_csv(out / "qp" / "goal1.csv").q
    assert np.abs(np.diff(q, axis=0)).max() <= 0.02 + 1e-9
    argv = [*SCARA, "--goal", UNREACHABLE, "--method", "qp", "--no-repair", "--out", str(out)]
    code, _, err = run(argv, capsys)
    assert code == 1
    row = json.loads((out / "summary.json").read_text())["moves"][0]
    assert "(repair disabled)" in row["message"] and row["repair"] == "none"


# --- obstacles in the outputs -----------------------------------------------------------------


def test_obstacles_reach_the_summary_and_the_table(tmp_path, capsys):
    out = tmp_path / "out"
    ball = "sphere:0.3,0.3,0.5,0.05"
    argv = [*SCARA, "--goal", REACHABLE, "--obstacle", ball, "--method", "qp", "--out", str(out)]
    code, stdout, err = run(argv, capsys)
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["obstacles"] == [
        {"kind": "sphere", "center": [0.3, 0.3, 0.5], "radius": 0.05, "name": "obstacle1"}
    ]
    (row,) = summary["moves"]
    assert row["min_clearance"] >= 0.01 - 1e-4
    assert row["closest_pair"][1] == "obstacle1" and row["message"] == "reached"
    header = stdout.splitlines()[0]
    assert "clear mm" in header and header.rstrip().endswith("message")
    assert f"{1e3 * row['min_clearance']:.2f}" in stdout


def test_the_path_figure_draws_the_obstacles(tmp_path):
    from sclerp_qp import plan, robots
    from sclerp_qp.apps.plots import path_figure
    from sclerp_qp.robot.obstacles import Box, Capsule, Sphere

    arm = robots.scara()
    T = arm.fk(np.array([0.3, 0.4, 0.1, 0.0]))
    result = plan(arm, np.array([0.0, 0.0, 0.1, 0.0]), T)
    bare = path_figure(arm, [result], ["goal1"]).axes[0]
    shapes = (Sphere((0.6, 0, 0.5), 0.05), Box((0, 0.6, 0.3), (0.05, 0.05, 0.05)))
    shapes += (Capsule((0.2, 0.2, 0.6), (0.3, 0.2, 0.6), 0.03), "scene")
    drawn = path_figure(arm, [result], ["goal1"], obstacles=shapes).axes[0]
    assert len(drawn.collections) == len(bare.collections) + 3  # sphere + capsule's two ends
    assert len(drawn.lines) == len(bare.lines) + 12 + 8  # box edges + capsule sides


# --- reruns and interrupted runs --------------------------------------------------------------


def test_a_rerun_removes_files_the_earlier_summary_listed(tmp_path, capsys):
    out = tmp_path / "out"
    base = [*SCARA, "--method", "qp", "--out", str(out)]
    assert run([*base, "--goal", REACHABLE, "--goal", "0.5,0.1,0.22,0,1,0,0"], capsys)[0] == 0
    assert (out / "qp" / "goal2.csv").is_file()
    assert run([*base, "--goal", REACHABLE], capsys)[0] == 0
    summary = json.loads((out / "summary.json").read_text())
    assert not (out / "qp" / "goal2.csv").exists() and not (out / "qp" / "goal2_timed.csv").exists()
    assert "qp/goal2.csv" not in summary["files"] and "qp/goal1.csv" in summary["files"]
    assert summary["stale"] == []
    written = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    assert written == {*summary["files"], "summary.json"}


def test_an_interrupted_run_is_accepted_and_its_leftovers_listed_as_stale(tmp_path, capsys):
    out = tmp_path / "out"
    (out / "qp").mkdir(parents=True)
    (out / "qp" / "goal1.csv").write_text("half")
    (out / "qp" / "goal7.csv").write_text("old")
    (out / "qp" / ".goal1.csv.tmp-abc.csv").write_text("torn")
    code, _, err = run([*SCARA, "--goal", REACHABLE, "--method", "qp", "--out", str(out)], capsys)
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stale"] == ["qp/goal7.csv"] and "qp/goal1.csv" in summary["files"]
    assert (out / "qp" / "goal7.csv").read_text() == "old"  # not ours to be sure: kept, listed
    assert not (out / "qp" / ".goal1.csv.tmp-abc.csv").exists()
    assert read_csv(out / "qp" / "goal1.csv").q.shape[1] == 4


def test_a_folder_with_another_name_is_still_refused(tmp_path, capsys):
    out = tmp_path / "out"
    (out / "qp").mkdir(parents=True)
    (out / "qp" / "goal1.csv").write_text("half")
    (out / "notes.txt").write_text("mine")
    line = one_line_error([*SCARA, "--goal", REACHABLE, "--out", str(out)], capsys)
    assert "holds no earlier sclerp-qp output; pass --force" in line


def test_an_atomic_write_leaves_the_old_file_when_interrupted(tmp_path):
    from sclerp_qp.apps.atomic import atomic_path

    path = tmp_path / "a.csv"
    path.write_text("old")
    with pytest.raises(KeyboardInterrupt), atomic_path(path) as temp:
        temp.write_text("half")
        raise KeyboardInterrupt
    assert path.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["a.csv"]
    with atomic_path(path) as temp:
        temp.write_text("new")
    assert path.read_text() == "new" and [p.name for p in tmp_path.iterdir()] == ["a.csv"]


# --- progress ---------------------------------------------------------------------------------


def test_the_progress_bar_stays_off_a_pipe(capsys):
    with stage("planning", bar=True) as report:
        pass
    err = capsys.readouterr().err
    assert report is None and "%|" not in err and "planning" in err


def test_a_rerun_deletes_only_our_files_inside_the_folder(tmp_path, capsys):
    out, victim = tmp_path / "out", tmp_path / "victim.csv"
    victim.write_text("keep")
    (out / "qp").mkdir(parents=True)
    (out / "qp" / "notes.txt").write_text("keep")
    listed = [str(victim), "../victim.csv", "qp/notes.txt", "qp/goal5.csv"]
    (out / "qp" / "goal5.csv").write_text("old")
    summary = {"generator": "sclerp-qp", "files": listed, "moves": []}
    (out / "summary.json").write_text(json.dumps(summary))
    code, _, err = run([*SCARA, "--goal", REACHABLE, "--method", "qp", "--out", str(out)], capsys)
    assert code == 0, err
    assert victim.read_text() == "keep" and (out / "qp" / "notes.txt").read_text() == "keep"
    assert not (out / "qp" / "goal5.csv").exists()


def test_files_beside_an_old_summary_without_a_file_list_are_listed_stale(tmp_path, capsys):
    out = tmp_path / "out"
    (out / "qp").mkdir(parents=True)
    (out / "qp" / "frame_1_goal1.png").write_bytes(b"old render")
    (out / "qp" / "goal3.csv").write_text("old")
    moves = [{"method": "qp", "move": "goal3", "csv": "qp/goal3.csv", "timed_csv": ""}]
    (out / "summary.json").write_text(json.dumps({"generator": "sclerp-qp", "moves": moves}))
    code, _, err = run([*SCARA, "--goal", REACHABLE, "--method", "qp", "--out", str(out)], capsys)
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stale"] == ["qp/frame_1_goal1.png"]
    assert not (out / "qp" / "goal3.csv").exists()


def test_a_negative_clearance_is_refused_with_or_without_obstacles(tmp_path, capsys):
    for extra in ([], ["--obstacle", "sphere:0.5,0.5,0.5,0.05"]):
        argv = [*SCARA, "--goal", REACHABLE, "--clearance", "-0.01", *extra]
        code, _, err = run([*argv, "--out", str(tmp_path / "out")], capsys)
        assert code == 2 and "--clearance: must be a number >= 0" in err
        assert not (tmp_path / "out").exists()  # refused before planning


# --- the edges: bounds, negative values, model files, interruptions ---------------------------


def test_ik_samples_zero_is_taken_as_the_api_takes_it(tmp_path, capsys):
    argv = [*SCARA, "--goal", REACHABLE, "--method", "qp", "--ik-samples", "0"]
    code, _, err = run([*argv, "--out", str(tmp_path / "out")], capsys)
    assert code == 0, err


def test_a_trajectory_sampled_too_finely_is_refused_before_any_file(tmp_path, capsys):
    out = tmp_path / "out"
    argv = [*SCARA, "--goal", REACHABLE, "--method", "qp", "--velocity-scale", "1e-6"]
    code, _, err = run([*argv, "--dt", "1e-4", "--out", str(out)], capsys)
    line = err.strip().splitlines()[-1]  # after the planning and timing stages
    assert code == 2 and "Traceback" not in err, err
    assert "dt (--dt) = 0.0001 s would sample qp's" in line and "at most 1000000" in line
    assert not [p for p in out.rglob("*") if p.is_file()]  # nothing written


@pytest.mark.parametrize("start", ["-inf,0,0.1,0", "-nan,0,0.1,0", "-Infinity,0,0.1,0"])
def test_a_start_beginning_with_minus_inf_or_nan_is_refused_by_its_own_parser(
    tmp_path, capsys, start
):
    argv = ["plan", "--robot", "scara", "--start", start, "--goal", REACHABLE]
    line = one_line_error([*argv, "--out", str(tmp_path / "out")], capsys)
    assert "--start" in line and "expected one argument" not in line


def test_model_files_by_case_directory_and_end_effector(tmp_path, capsys):
    from sclerp_qp import robots

    upper = tmp_path / "arm.XML"
    upper.write_text(robots.scara().to_mjcf())
    argv = ["plan", "--start", "0,0,0.1,0", "--goal", REACHABLE, "--method", "qp"]
    code, _, err = run(
        [*argv, "--robot", str(upper), "--ee", "ee", "--out", str(tmp_path / "a")], capsys
    )
    assert code == 0, err
    (tmp_path / "x.xml").mkdir()
    line = one_line_error([*argv, "--robot", str(tmp_path / "x.xml"), "--ee", "ee"], capsys)
    assert "x.xml' is a directory, not a file" in line
    line = one_line_error([*argv, "--robot", str(upper), "--ee", "hand"], capsys)
    assert "unknown end-effector site or body 'hand'" in line and "elbow_link" in line


def test_a_model_without_speed_limits_records_the_defaults_in_the_summary(tmp_path, capsys):
    from sclerp_qp import robots

    text = robots.scara().to_mjcf()
    plain = "\n".join(ln for ln in text.splitlines() if "velocity_limit/" not in ln)
    model = tmp_path / "arm.xml"
    model.write_text(plain)
    argv = ["plan", "--robot", str(model), "--ee", "ee", "--start", "0,0,0.1,0"]
    with pytest.warns(UserWarning, match="no speed limit for shoulder, elbow, quill, wrist"):
        code, _, err = run(
            [*argv, "--goal", REACHABLE, "--method", "qp", "--out", str(tmp_path / "o")], capsys
        )
    assert code == 0, err
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["assumed_limits"]["velocity"] == {
        "shoulder": pytest.approx(np.pi),
        "elbow": pytest.approx(np.pi),
        "quill": 0.5,
        "wrist": pytest.approx(np.pi),
    }
    assert summary["assumed_limits"]["acceleration"] == {}


def test_an_interrupted_stage_says_so(capsys):
    with pytest.raises(KeyboardInterrupt), stage("planning"):
        raise KeyboardInterrupt
    err = capsys.readouterr().err
    assert "interrupted after" in err and "done in" not in err
