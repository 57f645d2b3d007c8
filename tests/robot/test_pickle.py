"""A Robot pickles from its model text and plans bit for bit as the original."""

from __future__ import annotations

import copy
import pickle
import shutil

import mujoco
import numpy as np
import pytest

from sclerp_qp import robots
from sclerp_qp.apps.scenes import scene_path
from sclerp_qp.errors import InvalidRobotError
from sclerp_qp.robot.robot import Robot


def _arms() -> dict[str, Robot]:
    arms = {name: robots.get(name) for name in robots.BUNDLED}
    arms["baxter_door.xml"] = Robot.from_mjcf(scene_path("baxter_door.xml"), ee_site="ee")
    # A body as end effector: the constructor adds a site, and must add it again on the copy.
    arms["baxter_door.xml, body w2_link"] = Robot.from_mjcf(
        scene_path("baxter_door.xml"), ee_site="w2_link"
    )
    return arms


ARMS = _arms()


def _assert_same_kinematics(a: Robot, b: Robot, samples: int = 30) -> None:
    rng = np.random.default_rng(7)
    for q in rng.uniform(a.lower, a.upper, (samples, a.n)):
        np.testing.assert_array_equal(a.fk(q), b.fk(q))
        np.testing.assert_array_equal(a.jacobian(q), b.jacobian(q))


@pytest.mark.parametrize("name", list(ARMS))
def test_pickle_round_trip_is_bit_identical(name: str) -> None:
    robot = ARMS[name]
    copy_ = pickle.loads(pickle.dumps(robot))
    assert copy_ is not robot and copy_.data is not robot.data
    assert (copy_.names, copy_.ee_site, copy_.joint_types) == (
        robot.names,
        robot.ee_site,
        robot.joint_types,
    )
    for field in ("lower", "upper", "velocity_limits", "qpos_adr", "q_home"):
        np.testing.assert_array_equal(getattr(copy_, field), getattr(robot, field))
    np.testing.assert_array_equal(copy_.model.qpos0, robot.model.qpos0)
    assert copy_.model.nq == robot.model.nq and copy_.model.ngeom == robot.model.ngeom
    assert copy_.to_mjcf() == robot.to_mjcf()
    _assert_same_kinematics(robot, copy_)
    _assert_same_kinematics(robot, pickle.loads(pickle.dumps(copy_)), samples=5)


def test_deepcopy_is_an_independent_robot() -> None:
    robot = robots.get("scara")
    twin = copy.deepcopy(robot)
    q = (robot.lower + robot.upper) / 2.0
    T = twin.fk(q)
    robot.fk(robot.lower)  # moves the original's MjData only
    np.testing.assert_array_equal(twin._workspace().site_pose(), T)
    _assert_same_kinematics(robot, twin, samples=5)


def test_a_file_robot_is_rebuilt_from_its_text_where_the_file_is_gone(tmp_path) -> None:
    path = tmp_path / "door.xml"
    shutil.copy(scene_path("baxter_door.xml"), path)
    robot = Robot.from_mjcf(path, ee_site="ee")
    payload = pickle.dumps(robot)
    path.unlink()
    _assert_same_kinematics(robot, pickle.loads(payload))


def test_a_file_robot_is_rebuilt_from_the_pickled_text_not_the_edited_file(tmp_path) -> None:
    path = tmp_path / "door.xml"
    shutil.copy(scene_path("baxter_door.xml"), path)
    robot = Robot.from_mjcf(path, ee_site="ee")
    payload = pickle.dumps(robot)
    path.write_text("<mujoco><worldbody/></mujoco>")
    _assert_same_kinematics(robot, pickle.loads(payload), samples=5)


def _long_digits_spec_robot() -> Robot:
    """A Robot from a spec whose numbers need more than six significant digits."""
    spec = robots.get("panda").spec
    joint = spec.joints[1]
    joint.range = [joint.range[0] + 1.234567891e-4, joint.range[1] - 9.87654321e-5]
    spec.bodies[2].pos = spec.bodies[2].pos + np.array([1.23456789e-4, 0.0, -9.87654321e-5])
    return Robot.from_spec(spec, ee_site="ee")


def test_a_spec_robot_pickles_its_model_bit_for_bit() -> None:
    robot = _long_digits_spec_robot()
    twin = pickle.loads(pickle.dumps(robot))
    np.testing.assert_array_equal(twin.lower, robot.lower)
    np.testing.assert_array_equal(twin.upper, robot.upper)
    np.testing.assert_array_equal(twin.model.body_pos, robot.model.body_pos)
    _assert_same_kinematics(robot, twin, samples=5)
    # a copy of the copy too (a Ray actor may pickle what it received)
    _assert_same_kinematics(robot, pickle.loads(pickle.dumps(twin)), samples=5)
    assert twin.names == robot.names


def test_the_six_digit_xml_alone_would_not_be_exact() -> None:
    robot = _long_digits_spec_robot()
    rebuilt = Robot.from_spec(mujoco.MjSpec.from_string(robot.to_mjcf()), ee_site="ee")
    assert not np.array_equal(rebuilt.upper, robot.upper)
    assert not np.array_equal(rebuilt.model.body_pos, robot.model.body_pos)


def test_a_pickle_whose_text_cannot_be_parsed_names_the_file(tmp_path) -> None:
    path = tmp_path / "arm.xml"
    path.write_text(
        '<mujoco><include file="part.xml"/><worldbody><body><joint/>'
        '<geom size="0.1"/><site name="ee"/></body></worldbody></mujoco>'
    )
    (tmp_path / "part.xml").write_text('<mujoco><option timestep="0.01"/></mujoco>')
    robot = Robot.from_mjcf(path, ee_site="ee")
    payload = pickle.dumps(robot)
    path.unlink()  # the copy falls back to the text, whose include is not beside it
    with pytest.raises(InvalidRobotError, match="pickled model text"):
        pickle.loads(payload)
