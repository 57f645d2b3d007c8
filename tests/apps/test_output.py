"""Tests of apps.output: CSV round trip, pose columns, the output-folder policy, the table."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sclerp_qp import robots
from sclerp_qp.apps.folder import GENERATOR, OutputFolderError, prepare_out_dir, read_previous
from sclerp_qp.apps.output import (
    POSE_COLUMNS,
    MoveSummary,
    format_table,
    pose_columns,
    read_csv,
    read_timed_csv,
    timed_columns,
    write_csv,
    write_paths,
    write_summary,
    write_timed_csv,
)
from sclerp_qp.apps.timed import time_moves, timeline
from sclerp_qp.errors import InvalidInputError
from sclerp_qp.planning.result import PlanResult, Status


@pytest.fixture(scope="module")
def arm():
    return robots.baxter()


def joint_line(robot, q_a, q_b, rows: int = 12, method: str = "qp") -> PlanResult:
    """A hand-built PlanResult: a straight joint-space line, poses by FK."""
    q = np.linspace(q_a, q_b, rows)
    poses = np.array([robot.fk(x) for x in q])
    return PlanResult(
        q=q,
        poses=poses,
        T_start=poses[0],
        T_goal=poses[-1],
        method=method,
        status=Status.REACHED,
        success=True,
        final_position_error=0.0,
        final_orientation_error=0.0,
        max_limit_violation=0.0,
        violations=(),
        max_deviation_position=0.0,
        max_deviation_orientation=0.0,
        max_joint_step=float(np.abs(np.diff(q, axis=0)).max()),
        iterations=rows,
        seconds=0.01,
    )


def test_csv_round_trip_and_pose_columns_match_fk(arm, tmp_path):
    q_b = np.array([0.4, -0.5, 0.3, 1.2, -0.4, 0.8, 2.5])
    plan = joint_line(arm, np.zeros(7), q_b)
    path = write_csv(tmp_path / "qp" / "approach.csv", arm.names, plan)
    header = path.read_text().splitlines()[0].split(",")
    assert header == [*arm.names, *POSE_COLUMNS]
    back = read_csv(path)
    assert back.names == arm.names
    np.testing.assert_allclose(back.q, plan.q, atol=1e-9)
    for q, row in zip(back.q, back.pose, strict=True):
        T = arm.fk(q)
        np.testing.assert_allclose(row[:3], T[:3, 3], atol=1e-8)
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, row[3:] / np.linalg.norm(row[3:]))
        np.testing.assert_allclose(R.reshape(3, 3), T[:3, :3], atol=1e-8)


@settings(max_examples=25, deadline=None)
@given(st.floats(0.0, np.pi), st.floats(-np.pi, np.pi))
def test_pose_columns_keep_the_quaternion_sign_continuous(polar, azimuth):
    """Along a rotation about a fixed axis the quaternion never jumps to its antipode."""
    # A unit axis by construction: normalising drawn vectors underflows for ones like 3e-235.
    axis = np.array(
        [np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth), np.cos(polar)]
    )
    poses = []
    for theta in np.linspace(0.0, 2.0 * np.pi, 40):
        quat = np.r_[np.cos(theta / 2), np.sin(theta / 2) * axis]
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, quat)
        T = np.eye(4)
        T[:3, :3] = R.reshape(3, 3)
        poses.append(T)
    quats = pose_columns(np.array(poses))[:, 3:]
    assert quats[0, 0] >= 0.0
    assert np.all(np.einsum("ij,ij->i", quats[1:], quats[:-1]) > 0.0)
    np.testing.assert_allclose(np.linalg.norm(quats, axis=1), 1.0, atol=1e-12)


def test_write_csv_refuses_a_name_count_that_does_not_match(arm, tmp_path):
    plan = joint_line(arm, np.zeros(7), np.full(7, 0.1))
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        write_csv(tmp_path / "x.csv", arm.names[:3], plan)


def test_out_dir_policy(arm, tmp_path):
    fresh = prepare_out_dir(tmp_path / "new" / "deeper")
    assert fresh.is_dir()
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(OutputFolderError, match=r"not empty.*--force"):
        prepare_out_dir(foreign)
    assert prepare_out_dir(foreign, force=True) == foreign
    assert (foreign / "notes.txt").read_text() == "mine"  # nothing deleted
    ours = tmp_path / "ours"
    summaries = write_paths(
        prepare_out_dir(ours), arm.names, ["m"], {"qp": [joint_line(arm, np.zeros(7), np.ones(7))]}
    )
    write_summary(ours, summaries)
    assert json.loads((ours / "summary.json").read_text())["generator"] == GENERATOR
    assert prepare_out_dir(ours) == ours  # an earlier output is written into


def test_out_dir_that_cannot_be_written(tmp_path):
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    with pytest.raises(OutputFolderError, match="is a file"):
        prepare_out_dir(a_file)
    with pytest.raises(OutputFolderError, match="cannot be written"):
        prepare_out_dir(a_file / "sub")


def test_summary_and_table(arm, tmp_path):
    plans = {
        "pinv": [joint_line(arm, np.zeros(7), np.full(7, 0.2), method="pinv")],
        "qp": [joint_line(arm, np.zeros(7), np.full(7, 0.3))],
    }
    summaries = write_paths(tmp_path, arm.names, ["approach"], plans)
    assert [s.csv for s in summaries] == ["pinv/approach.csv", "qp/approach.csv"]
    assert all(isinstance(s, MoveSummary) and s.reached and s.rows == 12 for s in summaries)
    payload = json.loads(write_summary(tmp_path, summaries, task="seed").read_text())
    assert payload["task"] == "seed"
    assert [m["method"] for m in payload["moves"]] == ["pinv", "qp"]
    table = format_table(summaries, {("qp", "approach"): 0.0004})
    lines = table.splitlines()
    assert len(lines) == 4 and "gap mm" in lines[0]
    assert lines[3].split()[:4] == ["qp", "approach", "12", "yes"]
    assert lines[3].split()[-1] == "0.400" and lines[2].split()[-1] == "-"


def test_timed_csv_round_trip(arm, tmp_path):
    plan = joint_line(arm, np.zeros(7), np.array([0.4, -0.5, 0.3, 1.2, -0.4, 0.8, 1.5]))
    (part,) = time_moves(arm, [plan], velocity_scale=0.8)
    path = write_timed_csv(tmp_path / "m_timed.csv", arm.names, part, 0.02)
    header = path.read_text().splitlines()[0].split(",")
    assert header == timed_columns(arm.names) == ["t", *arm.names, *(
        f"{n}_vel" for n in arm.names), *(f"{n}_acc" for n in arm.names)]  # fmt: skip
    names, t, q, qd, qdd = read_timed_csv(path)
    assert names == arm.names and t[0] == 0.0 and t[-1] == pytest.approx(part.duration)
    q_ref, qd_ref, qdd_ref = part.trajectory.at(t)
    np.testing.assert_allclose(q, q_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(qd, qd_ref, rtol=1e-9, atol=1e-8)  # t is written to 10 digits
    np.testing.assert_allclose(qdd, qdd_ref, rtol=1e-9, atol=1e-9)
    with pytest.raises(InvalidInputError, match="not a timed CSV"):
        read_timed_csv(write_csv(tmp_path / "m.csv", arm.names, plan))


def test_moves_timed_through_share_one_clock(arm):
    q1, q2 = np.full(7, 0.3), np.array([0.3, -0.2, 0.6, 0.9, 0.3, 0.5, 0.3])
    plans = [joint_line(arm, np.zeros(7), q1), joint_line(arm, q1, q2)]
    apart = time_moves(arm, plans)
    through = time_moves(arm, plans, through=True)
    assert through[0].trajectory is through[1].trajectory
    assert through[0].end == through[1].start > 0.0
    # The corner is no turn back, so the motion need not stop there: faster than rest to rest.
    assert through[1].end < apart[0].duration + apart[1].duration
    t, q, _, _, move, starts = timeline(apart, 0.01)
    assert starts[1] == pytest.approx(apart[0].duration)
    assert t[-1] == pytest.approx(apart[0].duration + apart[1].duration)
    np.testing.assert_allclose(q[np.argmin(np.abs(t - starts[1]))], q1, atol=1e-3)  # at rest
    assert set(move.tolist()) == {0, 1}


def test_a_move_timed_through_warns_only_for_its_own_rows(arm):
    q1 = np.full(7, 0.3)
    q2 = np.array([0.3, 0.3, 0.3, -0.4, 0.3, 0.3, 0.3])  # e1 below its limit of -0.05
    plans = [joint_line(arm, np.zeros(7), q1), joint_line(arm, q1, q2)]
    first, second = time_moves(arm, plans, through=True)
    assert first.warning == ""
    assert "e1 reaches -0.4 at row 11" in second.warning
    assert "e1" in first.trajectory.warning  # the whole trajectory says so too


def test_an_earlier_runs_files_go_with_its_summary_before_the_first_file(tmp_path):
    out = tmp_path / "out"
    (out / "qp").mkdir(parents=True)
    names = ["qp/goal1.csv", "qp/goal2.csv", "qp/goal2_timed.csv"]
    for name in names:
        (out / name).write_text("earlier run")
    (out / "qp" / "goal9.csv").write_text("no summary lists it")
    summary = {"generator": GENERATOR, "files": names, "moves": []}
    (out / "summary.json").write_text(json.dumps(summary))
    previous = read_previous(out)
    # A rerun interrupted now leaves no old goal2_timed.csv beside its new goal2.csv.
    assert not (out / "summary.json").exists()
    assert not any((out / name).exists() for name in names)
    assert (out / "qp" / "goal9.csv").read_text() == "no summary lists it"
    assert previous.listed == frozenset(names)
