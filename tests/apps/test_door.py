"""Tests of apps.door: the seed's poses, the hinged door read from MuJoCo, the hinge check."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sclerp_qp import plan, robots
from sclerp_qp.apps import scenes
from sclerp_qp.apps.door import (
    MOVES,
    SEED_DOOR_ANGLE,
    get_task,
    hinge_task,
    home_pose,
    run_door,
    seed_task,
)
from sclerp_qp.apps.door_scene import DoorScene, default_scene
from sclerp_qp.errors import InvalidInputError, UnknownChoiceError
from sclerp_qp.geometry.screw import ScrewMotion
from sclerp_qp.geometry.so3 import rotation_angle

HANDLE_GAP_TARGET = 1e-3
"""The hinge task's qp path must keep the hand within 1 mm of the handle."""


@pytest.fixture(scope="module")
def scene():
    return default_scene()


@pytest.fixture(scope="module")
def hinge_report(tmp_path_factory):
    """The hinge task planned once with qp for this module."""
    out = tmp_path_factory.mktemp("hinge")
    return run_door(out, methods=("qp",), task="hinge")


def test_seed_task_is_the_papers_poses():
    """docs/design.md: g_handle, g_twist = Ry(-pi/2) at the same point, g_open on the 3pi/8 ray."""
    task = seed_task()
    assert task.move_names == MOVES
    np.testing.assert_array_equal(task.q_start, np.zeros(7))
    handle, twist, opened = task.goals
    np.testing.assert_allclose(handle[:3, :3], np.eye(3))
    np.testing.assert_allclose(handle[:3, 3], (0.0, 0.737165, 0.19135), atol=1e-12)
    R_twist = [[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]
    np.testing.assert_allclose(twist[:3, :3], R_twist)
    np.testing.assert_allclose(twist[:3, 3], handle[:3, 3])
    np.testing.assert_allclose(opened[:3, :3], R_twist)
    r = 1.037165 - 0.4
    np.testing.assert_allclose(
        opened[:3, 3], (r * math.cos(3 * math.pi / 8), r * math.sin(3 * math.pi / 8), 0.19135)
    )


def test_home_pose_is_baxter_at_zero():
    np.testing.assert_allclose(robots.baxter().fk(np.zeros(7)), home_pose(), atol=1e-12)
    np.testing.assert_allclose(home_pose()[:3, 3], (0.73339, 0.73339, 0.19135), atol=1e-5)


def test_hinge_task_agrees_with_the_scene_generator(scene):
    """Read from MuJoCo, the goals equal scenes.door_handle_pose (an independent formula)."""
    task = hinge_task(SEED_DOOR_ANGLE, scene=scene)
    expected = [
        scenes.door_handle_pose(0.0, 0.0),
        scenes.door_handle_pose(0.0, scenes.KNOB_TWIST_ANGLE),
        scenes.door_handle_pose(scenes.DOOR_OPEN_ANGLE, scenes.KNOB_TWIST_ANGLE),
    ]
    for goal, ref in zip(task.goals, expected, strict=True):
        np.testing.assert_allclose(goal, ref, atol=1e-9)
    seed = seed_task()
    for k in (0, 1):  # approach and twist are the seed's own poses
        np.testing.assert_allclose(task.goals[k], seed.goals[k], atol=1e-9)
    np.testing.assert_allclose(scene.hinge_axis, (0.0, 0.0, 1.0), atol=1e-12)
    np.testing.assert_allclose(scene.hinge_point[:2], scenes.DOOR_HINGE_POINT[:2], atol=1e-12)


@settings(max_examples=20, deadline=None)
@given(st.floats(0.05, 1.5))
def test_open_move_is_a_pure_rotation_about_the_hinge(scene, door_angle):
    """ScLERP from g_twist to g_open: screw axis = hinge axis, d = 0, theta = door angle."""
    task = hinge_task(door_angle, scene=scene)
    motion = ScrewMotion.between(task.goals[1], task.goals[2])
    assert abs(abs(motion.axis @ scene.hinge_axis) - 1.0) < 1e-9
    offset = motion.point - scene.hinge_point
    assert np.linalg.norm(np.cross(offset, scene.hinge_axis)) < 1e-9  # point on the hinge line
    assert abs(motion.d) < 1e-9
    assert motion.theta == pytest.approx(door_angle, abs=1e-9)
    # Every ScLERP pose keeps the handle's distance to the hinge: the hand stays on the arc.
    radius = np.linalg.norm(np.cross(task.goals[1][:3, 3] - scene.hinge_point, scene.hinge_axis))
    for T in motion.at(np.linspace(0.0, 1.0, 9)):
        r = np.linalg.norm(np.cross(T[:3, 3] - scene.hinge_point, scene.hinge_axis))
        assert r == pytest.approx(radius, abs=1e-9)


@settings(max_examples=25, deadline=None)
@given(st.floats(0.0, 1.5), st.floats(0.0, 1.5))
def test_fit_door_recovers_the_door_and_knob_angles(scene, door, knob):
    T = scene.handle_pose(door, knob)
    fitted = scene.fit_door(T)
    assert fitted == pytest.approx((door, knob), abs=1e-9)


def test_handle_gap_measures_the_distance_to_the_handle(scene):
    """Rows placed on the handle give no gap; a hand held off the arc gives its distance."""
    arm = robots.baxter()
    T_closed = scene.handle_pose(0.0, 0.0)
    q_at_handle = run_ik(arm, T_closed)
    gap = scene.handle_gap(q_at_handle[None])
    assert gap.position < 1e-6 and gap.orientation < 1e-5
    # The seed's g_open is not on the door's arc: about 0.17 m off (scenes' docstring: 0.19 m).
    q_seed_open = run_ik(arm, seed_task().goals[2])
    off = scene.handle_gap(q_seed_open[None]).position
    assert 0.1 < off < 0.25


def run_ik(arm, T_goal):
    """A configuration inside the limits at ``T_goal`` (the planner's last row)."""
    q = plan(arm, np.zeros(arm.n), T_goal, method="qp").q_final
    np.testing.assert_allclose(arm.fk(q), T_goal, atol=1e-4)
    return q


def test_hinge_task_qp_path_keeps_the_hand_on_the_handle(hinge_report):
    """Played in MuJoCo with the leaf and knob fitted per row: the hand stays within 1 mm."""
    report = hinge_report
    assert {s.move: s.reached for s in report.summaries} == dict.fromkeys(MOVES, True)
    for (method, move), gap in report.gaps.items():
        assert method == "qp" and move in ("twist", "open")
        assert gap.position <= HANDLE_GAP_TARGET, f"{move}: {1e3 * gap.position:.3f} mm"
    final = report.gaps[("qp", "open")]
    assert final.door_angle == pytest.approx(SEED_DOOR_ANGLE, abs=1e-3)
    assert final.knob_angle == pytest.approx(scenes.KNOB_TWIST_ANGLE, abs=1e-2)


def test_run_door_report_and_files(hinge_report):
    report = hinge_report
    names = {p.relative_to(report.out_dir).as_posix() for p in report.files}
    expected = (
        {f"qp/{m}.csv" for m in MOVES}
        | {f"qp/{m}_timed.csv" for m in MOVES}
        | {"qp/path.png", "qp/joints.png", "qp/joints_timed.png", "summary.json"}
    )
    assert names == expected  # one method: no comparison figure
    assert all(p.is_file() for p in report.files)
    assert "gap mm" in report.table()
    assert report.max_gap("qp") == max(g.position for g in report.gaps.values())


def test_bad_door_inputs(scene):
    with pytest.raises(InvalidInputError, match=r"door angle 120 deg is outside .*\[0, 90\] deg"):
        hinge_task(math.radians(120.0), scene=scene)
    with pytest.raises(InvalidInputError, match="finite"):
        hinge_task(float("nan"), scene=scene)
    with pytest.raises(UnknownChoiceError, match="valid choices: hinge, seed"):
        get_task("sliding")
    with pytest.raises(UnknownChoiceError, match="valid choices: pinv, qp"):
        run_door("/nonexistent/never-written", methods=("qp", "rrt"))
    with pytest.raises(UnknownChoiceError, match=r"site in baxter_door.xml 'grip'.*ee, handle"):
        DoorScene(scene.path, robots.BAXTER_NAMES, "grip")


def test_rotation_angle():
    c, s = math.cos(0.7), math.sin(0.7)
    assert rotation_angle(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])) == pytest.approx(0.7)


def test_run_door_times_each_move_from_rest_to_rest(hinge_report):
    report = hinge_report
    for planned, part in zip(report.results["qp"], report.timed["qp"], strict=True):
        traj = part.trajectory
        assert part.start == 0.0 and part.end == traj.duration > 0.0
        q, qd, _ = traj.at([0.0, traj.duration])
        np.testing.assert_allclose(q, planned.q[[0, -1]], atol=1e-12)
        np.testing.assert_allclose(qd, 0.0, atol=1e-9)
    durations = [s.duration for s in report.summaries]
    assert durations == [p.duration for p in report.timed["qp"]]
    assert "time s" in report.table()


def test_run_door_refuses_bad_timing_options_before_planning():
    with pytest.raises(InvalidInputError, match=r"velocity_scale \(--velocity-scale\)"):
        run_door("/nonexistent/never-written", methods=("qp",), velocity_scale=2.0)
    with pytest.raises(InvalidInputError, match=r"dt \(--dt\) must be a positive number"):
        run_door("/nonexistent/never-written", methods=("qp",), dt=0.0)
