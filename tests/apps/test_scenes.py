"""Tests of apps.scenes: committed files equal the generator, and the door is where the seed
needs it."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sclerp_qp import robots
from sclerp_qp.apps import scenes
from sclerp_qp.errors import UnknownChoiceError
from sclerp_qp.robot.robot import Robot

L = robots.BAXTER.reach
Z = robots.BAXTER.wrist_height
G_HANDLE_P = np.array([0.0, L - 0.3, Z])
R_TWIST = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # Ry(-π/2)
G_OPEN_P = np.array([(L - 0.4) * math.cos(3 * math.pi / 8), (L - 0.4) * math.sin(3 * math.pi / 8)])


def _door_model(door=0.0, knob=0.0, q=None):
    model = mujoco.MjModel.from_xml_path(str(scenes.scene_path("baxter_door.xml")))
    data = mujoco.MjData(model)
    data.qpos[model.joint("door_hinge").qposadr[0]] = door
    data.qpos[model.joint("knob_hinge").qposadr[0]] = knob
    if q is not None:
        data.qpos[:7] = q
    mujoco.mj_kinematics(model, data)
    return model, data


def test_committed_scenes_equal_the_generated_ones():
    assert scenes.check_scenes() == [], "run python -m sclerp_qp.apps.scenes"
    assert scenes.main(["--check"]) == 0


@pytest.mark.parametrize("name", sorted(scenes.GENERATORS))
def test_scenes_load_with_plain_mujoco(name):
    model = mujoco.MjModel.from_xml_path(str(scenes.scene_path(name)))
    assert model.site("ee").id >= 0
    assert np.all(model.opt.gravity == 0.0)


def test_baxter_scene_agrees_with_the_bundled_arm():
    bundled = robots.baxter()
    for name in ("baxter.xml", "baxter_door.xml"):
        loaded = Robot.from_mjcf(scenes.scene_path(name), ee_site="ee")
        assert loaded.names == bundled.names
        np.testing.assert_array_equal(loaded.lower, bundled.lower)
        np.testing.assert_array_equal(loaded.upper, bundled.upper)
        np.testing.assert_array_equal(loaded.velocity_limits, bundled.velocity_limits)
        for q in np.random.default_rng(0).uniform(bundled.lower, bundled.upper, (20, 7)):
            np.testing.assert_allclose(loaded.fk(q), bundled.fk(q), atol=1e-14)
            np.testing.assert_allclose(loaded.jacobian(q), bundled.jacobian(q), atol=1e-14)


def test_door_scene_robot_leaves_the_door_joints_out():
    robot = Robot.from_mjcf(scenes.scene_path("baxter_door.xml"), "ee")
    assert robot.n == 7 and robot.model.nq == 9
    assert "door_hinge" not in robot.names and "knob_hinge" not in robot.names


def test_handle_site_is_the_seeds_g_handle():
    _, data = _door_model()
    np.testing.assert_allclose(data.site("handle").xpos, G_HANDLE_P, atol=1e-15)
    np.testing.assert_allclose(data.site("handle").xmat.reshape(3, 3), np.eye(3), atol=1e-15)
    np.testing.assert_allclose(G_HANDLE_P, [0.0, 0.737165, 0.19135], atol=1e-12)
    np.testing.assert_allclose(scenes.door_handle_pose()[:3, 3], G_HANDLE_P, atol=1e-15)


def test_knob_twist_gives_the_seeds_g_twist():
    _, data = _door_model(knob=scenes.KNOB_TWIST_ANGLE)
    np.testing.assert_allclose(data.site("handle").xmat.reshape(3, 3), R_TWIST, atol=1e-12)
    np.testing.assert_allclose(data.site("handle").xpos, G_HANDLE_P, atol=1e-15)


@pytest.mark.parametrize("seed", range(5))
def test_door_handle_pose_matches_mujoco(seed):
    door, knob = np.random.default_rng(seed).uniform(0, math.pi / 2, 2)
    _, data = _door_model(door, knob)
    T = scenes.door_handle_pose(door, knob)
    np.testing.assert_allclose(data.site("handle").xpos, T[:3, 3], atol=1e-12)
    np.testing.assert_allclose(data.site("handle").xmat.reshape(3, 3), T[:3, :3], atol=1e-12)


def test_door_hinge_is_vertical_and_the_door_opens_towards_the_robot():
    _, data = _door_model(door=scenes.DOOR_OPEN_ANGLE)
    np.testing.assert_allclose(data.joint("door_hinge").xaxis, [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(data.joint("door_hinge").xanchor, scenes.DOOR_HINGE_POINT)
    p = data.site("handle").xpos
    assert p[0] > G_HANDLE_P[0] and p[1] < G_HANDLE_P[1]  # like the seed's g_open: +x, -y
    radius = np.linalg.norm(G_HANDLE_P[:2] - np.array(scenes.DOOR_HINGE_POINT[:2]))
    np.testing.assert_allclose(np.linalg.norm(p[:2] - scenes.DOOR_HINGE_POINT[:2]), radius)


def test_hinge_width_brings_the_handle_closest_to_the_seeds_g_open():
    def miss(width):
        hinge = np.array([width, scenes.DOOR_HINGE_POINT[1]])
        c, s = math.cos(scenes.DOOR_OPEN_ANGLE), math.sin(scenes.DOOR_OPEN_ANGLE)
        p = hinge + np.array([[c, -s], [s, c]]) @ (G_HANDLE_P[:2] - hinge)
        return np.linalg.norm(p - G_OPEN_P)

    widths = np.linspace(0.1, 1.5, 1401)
    best = widths[np.argmin([miss(w) for w in widths])]
    assert abs(scenes.DOOR_HINGE_POINT[0] - best) < 0.01
    assert miss(scenes.DOOR_HINGE_POINT[0]) < 0.2


def test_leaf_is_just_beyond_the_handle_and_clear_of_the_arm():
    for door in (0.0, scenes.DOOR_OPEN_ANGLE):
        model, data = _door_model(door=door)
        leaf = model.geom("door_leaf").id
        arm = [g for g in range(model.ngeom) if model.geom(g).name.endswith("_geom")]
        assert len(arm) == 7
        for g in arm:
            assert mujoco.mj_geomDistance(model, data, leaf, g, 1.0, None) > 0.01
    model, data = _door_model()
    face = data.geom("door_leaf").xpos[1] - model.geom("door_leaf").size[1]
    assert face - G_HANDLE_P[1] == pytest.approx(scenes.KNOB_STANDOFF)


def test_door_geoms_collide_with_the_arm_only():
    model, _ = _door_model()
    leaf, link = model.geom("door_leaf"), model.geom("w2_geom")
    assert (leaf.contype & link.conaffinity) or (link.contype & leaf.conaffinity)
    other = model.geom("s0_geom")
    assert not (other.contype & link.conaffinity) and not (link.contype & other.conaffinity)


def test_write_check_and_regenerate(tmp_path, monkeypatch):
    written = scenes.write_scenes(tmp_path)
    assert sorted(p.name for p in written) == sorted(scenes.GENERATORS)
    assert scenes.check_scenes(tmp_path) == []
    (tmp_path / "baxter.xml").write_text("<mujoco/>")
    assert scenes.check_scenes(tmp_path) == ["baxter.xml"]
    assert scenes.main(["--check", "--dir", str(tmp_path)]) == 1
    monkeypatch.setattr(scenes, "scenes_dir", lambda: tmp_path / "fresh")
    path = scenes.scene_path("baxter_door.xml")
    assert path == tmp_path / "fresh" / "baxter_door.xml"
    assert path.read_text() == scenes.baxter_door_mjcf()


def test_unknown_scene_lists_the_scenes():
    with pytest.raises(UnknownChoiceError, match=r"'door\.xml'; valid choices: baxter\.xml"):
        scenes.scene_path("door.xml")


def test_cli_scenes_check():
    from sclerp_qp.apps.cli import main

    assert main(["scenes", "--check"]) == 0
