"""Tests for sclerp_qp.robot.poe: the product of exponentials equals MuJoCo's kinematics."""

from __future__ import annotations

import pickle
from types import SimpleNamespace

import numpy as np
import pytest

from sclerp_qp import robots
from sclerp_qp.apps.scenes import scene_path
from sclerp_qp.geometry.so3 import rotation_vector
from sclerp_qp.robot import poe
from sclerp_qp.robot.poe import batch_kinematics, poe_chain
from sclerp_qp.robot.robot import Robot

# Rotated and offset body frames, a joint with a non-zero ref, a slide joint, and a hinge on the
# chain that is not the robot's (frozen at its qpos0, i.e. its ref).
TILTED = """
<mujoco><compiler angle="radian"/>
  <worldbody>
    <body pos="0.1 -0.2 0.3" quat="0.9 0.1 0.3 -0.2">
      <joint name="a" axis="0.2 0.3 1" range="-2 2" ref="0.4"/>
      <geom size="0.05" mass="1"/>
      <body pos="0.3 0.1 0" euler="0.3 -0.5 1.1">
        <joint name="frozen" axis="1 0 0" range="-1 1" ref="0.7"/>
        <joint name="b" axis="0 1 0" range="-2 2"/>
        <geom size="0.05" mass="1"/>
        <body pos="0 0.25 0.1" euler="1.2 0.1 0.4">
          <joint name="c" type="slide" axis="1 1 0" range="-0.2 0.3"/>
          <geom size="0.05" mass="1"/>
          <body pos="0.2 0 0" euler="0 0.7 0">
            <joint name="d" axis="0 0 1" range="-3 3" ref="-1.0"/>
            <geom size="0.05" mass="1"/>
            <site name="ee" pos="0.1 0.05 -0.02" euler="0.2 0.3 0.4"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

URDF = """<robot name="a"><link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/>
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
  <origin xyz="0 0 0.2" rpy="0.1 0.2 0.3"/><axis xyz="0 0 1"/>
  <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
<joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/>
  <origin xyz="0.3 0 0" rpy="0 1.0 0"/><axis xyz="1 0 0"/>
  <limit lower="-0.1" upper="0.2" effort="1" velocity="1"/></joint>
<joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
  <origin xyz="0.1 0.2 0" rpy="0.5 0 0"/><axis xyz="0 1 0"/>
  <limit lower="-2" upper="2" effort="1" velocity="1"/></joint></robot>"""


def _urdf_arm(tmp_path) -> Robot:
    path = tmp_path / "arm.urdf"
    path.write_text(URDF)
    with pytest.warns(UserWarning, match="without mass or inertia"):
        return Robot.from_mjcf(path, "l3")


def _arms(tmp_path) -> dict[str, Robot]:
    arms = {name: robots.get(name) for name in robots.BUNDLED}
    arms["baxter_door.xml"] = Robot.from_mjcf(scene_path("baxter_door.xml"), ee_site="ee")
    arms["tilted"] = Robot.from_mjcf(TILTED, "ee", joints=["a", "b", "c", "d"])
    arms["tilted, joints out of chain order"] = Robot.from_mjcf(
        TILTED, "ee", joints=["d", "b", "a", "c"]
    )
    arms["urdf"] = _urdf_arm(tmp_path)
    return arms


def test_every_arm_has_a_chain_equal_to_mujoco(tmp_path):
    for name, robot in _arms(tmp_path).items():
        chain = poe_chain(robot)
        assert chain is not None, name
        rng = np.random.default_rng(1)
        # inside the limits and beyond them: the PoE is the kinematics, not a fit
        Q = rng.uniform(robot.lower - 0.5, robot.upper + 0.5, (25, robot.n))
        T, J = chain.kinematics(Q)
        assert T.shape == (25, 4, 4) and J.shape == (25, 6, robot.n)
        for k, q in enumerate(Q):
            T_mj, J_mj = robot.kinematics(q)
            np.testing.assert_allclose(T[k], T_mj, atol=1e-12, err_msg=name)
            np.testing.assert_allclose(J[k], J_mj, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(chain.fk(Q[:1])[0], robot.fk(Q[0]), atol=1e-12)


@pytest.mark.parametrize("name", sorted(robots.BUNDLED))
def test_the_spatial_jacobian_is_the_derivative_of_the_pose(name):
    """Column i of J_s is the spatial twist of joint i: T(q + h e_i) T(q)^-1 = exp([J_i] h)."""
    robot = robots.get(name)
    chain = poe_chain(robot)
    assert chain is not None
    q = np.random.default_rng(4).uniform(robot.lower, robot.upper)
    h = 1e-6
    T0, J = chain.kinematics(q[None])
    T0, J = T0[0], J[0]
    Q = q + h * np.eye(robot.n)
    for i, T in enumerate(chain.fk(Q)):
        D = T @ np.linalg.inv(T0)
        w = rotation_vector(D[:3, :3]) / h
        # v_s of the body point at the world origin: dp/dh - w x p at p = 0 is D's translation
        v = D[:3, 3] / h
        np.testing.assert_allclose(np.concatenate([v, w]), J[:, i], atol=1e-5)


def test_the_chain_is_cached_and_rebuilt_on_a_pickled_copy():
    robot = robots.panda()
    chain = poe_chain(robot)
    assert poe_chain(robot) is chain
    copy = pickle.loads(pickle.dumps(robot))
    other = poe_chain(copy)
    assert other is not None and other is not chain
    np.testing.assert_array_equal(other.screws, chain.screws)


def test_a_robot_whose_kinematics_the_chain_does_not_match_has_none():
    robot = robots.ur5e()

    def shifted(q):
        T, J = robot.kinematics(q)
        T[0, 3] += 1e-6
        return T, J

    fake = SimpleNamespace(
        model=robot.model,
        n=robot.n,
        names=robot.names,
        qpos_adr=robot.qpos_adr,
        site_id=robot.site_id,
        lower=robot.lower,
        upper=robot.upper,
        kinematics=shifted,
    )
    assert poe_chain(fake) is None
    assert poe_chain(SimpleNamespace(n=2)) is None  # no MuJoCo model at all


def test_batch_kinematics_equals_mujoco_with_and_without_a_chain(monkeypatch):
    robot = robots.ur5e()
    Q = np.random.default_rng(5).uniform(robot.lower, robot.upper, (6, robot.n))
    expected = [robot.kinematics(q) for q in Q]
    T, J = batch_kinematics(robot, Q)
    np.testing.assert_allclose(T, [e[0] for e in expected], atol=1e-9)
    np.testing.assert_allclose(J, [e[1] for e in expected], atol=1e-9)
    monkeypatch.setattr(poe, "poe_chain", lambda robot: None)  # the row-by-row path
    T, J = batch_kinematics(robot, Q)
    np.testing.assert_array_equal(T, [e[0] for e in expected])
    np.testing.assert_array_equal(J, [e[1] for e in expected])
