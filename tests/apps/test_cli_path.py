"""sclerp-qp path: the outputs of plan plus every waypoint's account, exit codes as plan's."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.apps.cli import main

Q0 = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.0])


def _poses_file(tmp_path, poses, header=True, index=False):
    lines = ["x,y,z,qw,qx,qy,qz"] if header else []
    for i, T in enumerate(poses):
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, T[:3, :3].ravel())
        values = [*T[:3, 3], *quat]
        lines.append(",".join(([str(i)] if index else []) + [repr(float(v)) for v in values]))
    path = tmp_path / "poses.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


def _line(count=8):
    robot = sq.robots.panda()
    T0 = robot.fk(Q0)
    out = []
    for k in range(count):
        T = T0.copy()
        T[0, 3] += 0.02 * k
        out.append(T)
    return robot, out


@pytest.mark.usefixtures("quick_figures")
def test_a_path_writes_plans_outputs_and_each_waypoints_errors(tmp_path, capsys):
    robot, poses = _line()
    csv = _poses_file(tmp_path, poses, index=True)
    out = tmp_path / "out"
    assert main(["path", "--robot", "panda", "--poses", str(csv), "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    waypoints = summary["waypoints"]
    assert waypoints["count"] == len(poses) and waypoints["failure"] is None
    assert max(waypoints["position_error"]) <= 1e-4 and waypoints["mjac_deg"] < 7.0
    rows = np.loadtxt(out / "qp" / "path.csv", delimiter=",", skiprows=1)[:, : robot.n]
    for row, T in zip(rows[waypoints["row"]], poses, strict=True):  # the CSV's rows, by FK
        assert np.linalg.norm(robot.fk(row)[:3, 3] - T[:3, 3]) <= 1e-4
    assert (out / "qp" / "path_timed.csv").is_file() and (out / "qp" / "path.png").is_file()
    assert "every waypoint reached" in capsys.readouterr().out


@pytest.mark.usefixtures("quick_figures")
def test_a_failed_path_exits_1_naming_its_waypoint(tmp_path, capsys):
    _, poses = _line()
    poses[5] = poses[5].copy()
    poses[5][:3, 3] += [2.0, 0.0, 0.0]
    csv = _poses_file(tmp_path, poses, header=False)
    out = tmp_path / "out"
    assert main(["path", "--robot", "panda", "--poses", str(csv), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "waypoint 5" in err and "unreachable" in err
    assert json.loads((out / "summary.json").read_text())["waypoints"]["failure"]["waypoint"] == 5


@pytest.mark.parametrize(
    "extra, match",
    [(["--max-waypoint-step", "0"], "max-waypoint-step"), (["--method", "pinv"], "unrecognized")],
)
def test_bad_options_exit_2(tmp_path, capsys, extra, match):
    _, poses = _line(3)
    csv = _poses_file(tmp_path, poses)
    argv = ["path", "--robot", "panda", "--poses", str(csv), "--out", str(tmp_path / "o")]
    with pytest.raises(SystemExit) as exit_:
        main(argv + extra)
    assert exit_.value.code == 2 and match in capsys.readouterr().err


def test_a_bad_start_exits_2(tmp_path, capsys):
    _, poses = _line(3)
    csv = _poses_file(tmp_path, poses)
    argv = ["path", "--robot", "panda", "--poses", str(csv), "--out", str(tmp_path / "o")]
    assert main([*argv, "--start", "0,0"]) == 2
    assert "7" in capsys.readouterr().err


def test_a_missing_poses_file_exits_2(tmp_path, capsys):
    argv = ["path", "--robot", "panda", "--poses", str(tmp_path / "none.csv")]
    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    assert "cannot read the poses file" in capsys.readouterr().err
