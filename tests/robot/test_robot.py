"""Tests of sclerp_qp.robot: FK against an independent product of exponentials, the spatial
Jacobian against finite differences, MJCF round trips, and every input error."""

from __future__ import annotations

import pickle

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sclerp_qp as sq
from sclerp_qp import robots
from sclerp_qp.errors import (
    InvalidConfigurationError,
    InvalidRobotError,
    InvalidTransformError,
    UnknownChoiceError,
)
from sclerp_qp.robot.joints import (
    DEFAULT_ACCELERATION_LIMITS,
    DEFAULT_VELOCITY_LIMITS,
    UNLIMITED_HINGE_RANGE,
)
from sclerp_qp.robot.robot import Robot

# -- independent reference math -----------------------------------------------------------------


def _hat(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _exp_twist(w: np.ndarray, v: np.ndarray, theta: float) -> np.ndarray:
    """exp([S] θ) for a screw S = (v, ω) with |ω| = 1 or ω = 0, |v| = 1 (Lynch & Park 3.88)."""
    T = np.eye(4)
    if np.linalg.norm(w) == 0.0:
        T[:3, 3] = v * theta
        return T
    W = _hat(w)
    T[:3, :3] = np.eye(3) + np.sin(theta) * W + (1 - np.cos(theta)) * W @ W
    G = np.eye(3) * theta + (1 - np.cos(theta)) * W + (theta - np.sin(theta)) * W @ W
    T[:3, 3] = G @ v
    return T


def poe(axes, points, types, home, q) -> np.ndarray:
    """T(q) = exp([S_1] q_1) ... exp([S_n] q_n) M."""
    T = np.eye(4)
    for w, p, kind, th in zip(axes, points, types, q, strict=True):
        w = np.asarray(w, float)
        if kind == "revolute":
            T = T @ _exp_twist(w, -np.cross(w, np.asarray(p, float)), th)
        else:
            T = T @ _exp_twist(np.zeros(3), w, th)
    return T @ home


def spatial_twist_fd(robot: Robot, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central differences of FK as spatial twists, (dT T^-1)^vee = [v_s; ω_s], per joint."""
    J = np.empty((6, robot.n))
    T_inv = np.linalg.inv(robot.fk(q))
    for i in range(robot.n):
        dq = np.zeros(robot.n)
        dq[i] = h
        dT = (robot.fk(q + dq) - robot.fk(q - dq)) / (2 * h)
        X = dT @ T_inv
        J[:3, i] = X[:3, 3]
        J[3:, i] = (X[2, 1], X[0, 2], X[1, 0])
    return J


def _rotation(rng: np.random.Generator) -> np.ndarray:
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q @ np.diag(np.sign(np.diag(R)))
    return Q if np.linalg.det(Q) > 0 else -Q


def _random_chain(seed: int, n: int, prismatic: set[int] = frozenset()):
    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    points = rng.uniform(-0.5, 0.5, size=(n, 3))
    types = tuple("prismatic" if i in prismatic else "revolute" for i in range(n))
    home = np.eye(4)
    home[:3, :3] = _rotation(rng)
    home[:3, 3] = rng.uniform(-1, 1, 3)
    return axes, points, types, home


def _chain_robot(axes, points, types, home, lower=-3.0, upper=3.0) -> Robot:
    n = len(axes)
    return Robot.from_screws(axes, points, home, [lower] * n, [upper] * n, joint_types=types)


# -- forward kinematics -------------------------------------------------------------------------


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 7),
    prismatic=st.sets(st.integers(0, 6), max_size=3),
)
def test_from_screws_fk_equals_product_of_exponentials(seed, n, prismatic):
    axes, points, types, home = _random_chain(seed, n, {i for i in prismatic if i < n})
    robot = _chain_robot(axes, points, types, home)
    rng = np.random.default_rng(seed + 1)
    for _ in range(5):
        q = rng.uniform(-3, 3, n)
        np.testing.assert_allclose(robot.fk(q), poe(axes, points, types, home, q), atol=1e-10)


def test_fk_at_zero_is_home_even_outside_limits():
    axes, points, types, home = _random_chain(3, 4)
    robot = _chain_robot(axes, points, types, home, lower=0.5, upper=1.0)
    np.testing.assert_array_equal(robot.model.qpos0, np.zeros(4))
    np.testing.assert_allclose(robot.fk(robot.q_home), home, atol=1e-11)
    np.testing.assert_allclose(robot.limit_violation(np.zeros(4)), [0.5] * 4)


def test_kinematics_fast_path_equals_checked_calls():
    robot = robots.baxter()
    q = np.random.default_rng(0).uniform(robot.lower, robot.upper)
    T, J = robot.kinematics(q)
    np.testing.assert_array_equal(T, robot.fk(q))
    np.testing.assert_array_equal(J, robot.jacobian(q))
    T[0, 0] = 99.0
    assert robot.kinematics(q)[0][0, 0] != 99.0


# -- spatial Jacobian ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(robots.BUNDLED))
def test_spatial_jacobian_equals_finite_differences(name):
    robot = robots.get(name)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = rng.uniform(robot.lower, robot.upper)
        np.testing.assert_allclose(robot.jacobian(q), spatial_twist_fd(robot, q), atol=1e-6)


def test_spatial_jacobian_of_random_chain_with_prismatic_joints():
    axes, points, types, home = _random_chain(7, 6, {1, 4})
    robot = _chain_robot(axes, points, types, home)
    q = np.random.default_rng(2).uniform(-2, 2, 6)
    np.testing.assert_allclose(robot.jacobian(q), spatial_twist_fd(robot, q), atol=1e-6)


def test_spatial_jacobian_ignores_other_joints_of_the_scene():
    xml = _arm_with_door_xml()
    robot = Robot.from_mjcf(xml, "ee")
    assert robot.names == ("a", "b")
    assert robot.model.nv == 3
    q = np.array([0.3, -0.7])
    np.testing.assert_allclose(robot.jacobian(q), spatial_twist_fd(robot, q), atol=1e-6)
    assert robot.data.qpos[robot.model.joint("door").qposadr[0]] == 0.0


# -- prismatic joints ---------------------------------------------------------------------------


def test_prismatic_joint_moves_ee_along_its_axis_by_exactly_q():
    axes, points, types, home = _random_chain(11, 5, {2})
    robot = _chain_robot(axes, points, types, home)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-2, 2, 5)
        s = rng.uniform(-1, 1)
        q2 = q.copy()
        q2[2] += s
        T1, J = robot.kinematics(q)
        T2 = robot.fk(q2)
        moved = T2[:3, 3] - T1[:3, 3]
        axis = J[:3, 2]  # ω_1..ω_2 rotate the slide axis; a prismatic column is (R v, 0)
        np.testing.assert_allclose(np.linalg.norm(axis), 1.0, atol=1e-12)
        np.testing.assert_allclose(J[3:, 2], 0.0, atol=1e-12)
        np.testing.assert_allclose(moved, s * axis, atol=1e-12)
        np.testing.assert_allclose(T2[:3, :3], T1[:3, :3], atol=1e-12)


def test_prismatic_joint_needs_no_point():
    robot = Robot.from_screws(
        [(0, 0, 1), (1, 0, 0)],
        [(0, 0, 0), None],
        np.eye(4),
        [-1, 0],
        [1, 0.5],
        joint_types=["revolute", "prismatic"],
    )
    np.testing.assert_allclose(robot.fk([np.pi / 2, 0.25])[:3, 3], [0, 0.25, 0], atol=1e-12)
    assert robot.joint_types == ("revolute", "prismatic")
    np.testing.assert_array_equal(
        robot.velocity_limits,
        [DEFAULT_VELOCITY_LIMITS["revolute"], DEFAULT_VELOCITY_LIMITS["prismatic"]],
    )


# -- configurations -----------------------------------------------------------------------------


def test_limit_violation_and_clip():
    robot = robots.baxter()
    q = robot.q_home
    q[0] = robot.upper[0] + 0.2
    q[3] = robot.lower[3] - 0.1
    np.testing.assert_allclose(robot.limit_violation(q), [0.2, 0, 0, 0.1, 0, 0, 0], atol=1e-12)
    clipped = robot.clip(q)
    assert clipped[0] == robot.upper[0] and clipped[3] == robot.lower[3]
    np.testing.assert_array_equal(robot.limit_violation(clipped), np.zeros(7))


def test_attributes_are_read_only():
    robot = robots.scara()
    with pytest.raises(ValueError, match="read-only"):
        robot.lower[0] = 0.0
    robot.q_home[0] = 5.0
    assert robot.q_home[0] == 0.0


@pytest.mark.parametrize(
    ("q", "message"),
    [
        (np.zeros(6), "q must have 7 entries"),
        ([0, 0, 0, np.nan, 0, 0, 0], "NaN"),
        (np.zeros((7, 1)), "q must have 7 entries"),
        ("abc", "numeric"),
    ],
)
def test_bad_configuration_is_refused(q, message):
    robot = robots.baxter()
    for call in (robot.fk, robot.jacobian, robot.check_q, robot.limit_violation, robot.clip):
        with pytest.raises(InvalidConfigurationError, match=message):
            call(q)


# -- MJCF ---------------------------------------------------------------------------------------


def _arm_with_door_xml() -> str:
    return """
<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body name="l1">
      <joint name="a" axis="0 0 1" range="-2 2"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>
      <body name="l2" pos="0.3 0 0">
        <joint name="b" axis="0 1 0" range="-2 2"/>
        <geom type="capsule" fromto="0 0 0 0.2 0 0.1" size="0.02"/>
        <site name="ee" pos="0.2 0 0.1" quat="0.9 0.1 0.3 0.2"/>
      </body>
    </body>
    <body name="leaf" pos="1 1 0">
      <joint name="door" axis="0 0 1" range="0 1.5"/>
      <geom type="box" size="0.3 0.02 1"/>
      <site name="handle"/>
    </body>
  </worldbody>
</mujoco>"""


def test_to_mjcf_round_trip():
    robot = robots.panda()
    again = Robot.from_mjcf(robot.to_mjcf(), "ee")
    assert again.names == robot.names
    np.testing.assert_array_equal(again.lower, robot.lower)
    np.testing.assert_array_equal(again.upper, robot.upper)
    np.testing.assert_array_equal(again.velocity_limits, robot.velocity_limits)
    q = np.random.default_rng(4).uniform(robot.lower, robot.upper)
    np.testing.assert_array_equal(again.fk(q), robot.fk(q))


def test_from_mjcf_file_and_joint_selection(tmp_path):
    path = tmp_path / "arm.xml"
    path.write_text(_arm_with_door_xml())
    robot = Robot.from_mjcf(path, "ee", joints=["b"])
    assert robot.names == ("b",)
    assert robot.qpos_adr.tolist() == [1] and robot.dof_adr.tolist() == [1]
    full = Robot.from_mjcf(str(path), "ee")
    np.testing.assert_allclose(robot.fk([0.4]), full.fk([0.0, 0.4]), atol=1e-15)
    assert "<mujoco" in robot.to_mjcf()


def test_from_mjcf_unlimited_hinge_gets_documented_range():
    xml = _arm_with_door_xml().replace(
        '<joint name="a" axis="0 0 1" range="-2 2"/>', '<joint name="a" axis="0 0 1"/>'
    )
    robot = Robot.from_mjcf(xml, "ee")
    assert robot.lower[0] == -UNLIMITED_HINGE_RANGE and robot.upper[0] == UNLIMITED_HINGE_RANGE
    j = robot.model.joint("a")
    assert robot.model.jnt_limited[j.id]
    np.testing.assert_array_equal(j.range, [-UNLIMITED_HINGE_RANGE, UNLIMITED_HINGE_RANGE])


def test_from_mjcf_body_as_end_effector_and_urdf(tmp_path):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(
        """<robot name="two">
  <link name="base"/>
  <link name="upper"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tool"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="upper"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="upper"/><child link="tool"/>
    <origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
</robot>"""
    )
    robot = Robot.from_mjcf(urdf, "tool")
    assert robot.names == ("j1", "j2")
    np.testing.assert_allclose(robot.lower, [-1, -2])
    np.testing.assert_allclose(robot.fk([np.pi / 2, 0.3])[:3, 3], [0, 0.5, 0], atol=1e-12)


_URDF_SPEEDS = """<robot name="two">
  <link name="base"/>
  <link name="upper"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tool"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="upper"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="2.5"/></joint>
  <joint name="j2" type="prismatic"><parent link="upper"/><child link="tool"/>
    <origin xyz="0.5 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.2" effort="1" velocity="0"/></joint>
</robot>"""


def test_urdf_velocity_limits_are_read(tmp_path):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(_URDF_SPEEDS)
    robot = Robot.from_mjcf(urdf, "tool")
    # j1 from <limit velocity="2.5">; j2's 0 means "unspecified" in URDF: the default speed.
    np.testing.assert_array_equal(
        robot.velocity_limits, [2.5, DEFAULT_VELOCITY_LIMITS["prismatic"]]
    )
    np.testing.assert_array_equal(
        robot.acceleration_limits,
        [DEFAULT_ACCELERATION_LIMITS["revolute"], DEFAULT_ACCELERATION_LIMITS["prismatic"]],
    )
    # ... and kept when the robot is written out as MJCF,
    again = Robot.from_mjcf(robot.to_mjcf(), "tool")
    np.testing.assert_array_equal(again.velocity_limits, robot.velocity_limits)
    # given as text, or pickled (a process pool's workers), with the file there or gone.
    text = Robot.from_mjcf(_URDF_SPEEDS, "tool")
    np.testing.assert_array_equal(text.velocity_limits, robot.velocity_limits)
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(robot)).velocity_limits, [2.5, 0.5])
    urdf.unlink()
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(robot)).velocity_limits, [2.5, 0.5])


def test_urdf_with_a_non_numeric_speed_is_refused(tmp_path):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(_URDF_SPEEDS.replace('velocity="2.5"', 'velocity="fast"'))
    with pytest.raises(InvalidRobotError, match="joint 'j1' has a non-numeric velocity limit"):
        Robot.from_mjcf(urdf, "tool")


@pytest.mark.parametrize("speed", ["-1", "nan", "inf"])
def test_urdf_with_a_negative_or_non_finite_speed_is_refused(tmp_path, speed):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(_URDF_SPEEDS.replace('velocity="2.5"', f'velocity="{speed}"'))
    with pytest.raises(InvalidRobotError, match=f"joint 'j1' has velocity limit '{speed}'"):
        Robot.from_mjcf(urdf, "tool")


@pytest.mark.parametrize("suffix", [".XML", ".Xml", ".MJCF", ".URDF"])
def test_model_files_load_whatever_the_case_of_their_suffix(tmp_path, suffix):
    text = _URDF_SPEEDS if suffix == ".URDF" else robots.scara().to_mjcf()
    path = tmp_path / f"arm{suffix}"
    path.write_text(text)
    robot = Robot.from_mjcf(path, "tool" if suffix == ".URDF" else "ee")
    assert robot.n == 2 if suffix == ".URDF" else robot.n == 4


def test_a_directory_named_like_a_model_file_is_called_a_directory(tmp_path):
    (tmp_path / "x.xml").mkdir()
    with pytest.raises(InvalidRobotError, match=r"x\.xml' is a directory, not a file"):
        Robot.from_mjcf(tmp_path / "x.xml", "ee")


def test_from_spec_with_extra_geom_leaves_original_unchanged():
    robot = robots.baxter()
    spec = robot.spec
    spec.worldbody.add_geom(
        name="box",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.1, 0.1, 0.1],
        pos=[0.5, 0.5, 0.0],
    )
    with_box = Robot.from_spec(spec, "ee")
    assert with_box.model.ngeom == robot.model.ngeom + 1
    assert with_box.model.geom("box").id >= 0
    assert robot.spec.geom("box") is None
    q = np.random.default_rng(5).uniform(robot.lower, robot.upper)
    np.testing.assert_array_equal(with_box.fk(q), robot.fk(q))


def test_velocity_limits_travel_in_the_mjcf():
    robot = robots.baxter()
    np.testing.assert_array_equal(
        Robot.from_mjcf(robot.to_mjcf(), "ee").velocity_limits, [1.5] * 4 + [4.0] * 3
    )


def test_acceleration_limits_travel_in_the_mjcf():
    robot = Robot.from_screws(**_with(acceleration_limits=[7.0, 2.5, 0.75]))
    np.testing.assert_array_equal(robot.acceleration_limits, [7.0, 2.5, 0.75])
    assert '<numeric name="acceleration_limit/j1" data="2.5"' in robot.to_mjcf()
    again = Robot.from_mjcf(robot.to_mjcf(), "ee")
    np.testing.assert_array_equal(again.acceleration_limits, [7.0, 2.5, 0.75])


def test_acceleration_limits_default_by_joint_type():
    robot = Robot.from_screws(**_GOOD)
    r, p = DEFAULT_ACCELERATION_LIMITS["revolute"], DEFAULT_ACCELERATION_LIMITS["prismatic"]
    np.testing.assert_array_equal(robot.acceleration_limits, [r, r, p])
    # The default reaches the default speed from rest in 0.5 s.
    assert r * 0.5 == pytest.approx(DEFAULT_VELOCITY_LIMITS["revolute"])
    assert p * 0.5 == pytest.approx(DEFAULT_VELOCITY_LIMITS["prismatic"])


def test_a_bad_acceleration_numeric_is_refused():
    xml = (
        robots.scara()
        .to_mjcf()
        .replace(
            'name="acceleration_limit/elbow" data="6"', 'name="acceleration_limit/elbow" data="-1"'
        )
    )
    with pytest.raises(
        InvalidRobotError, match="'acceleration_limit/elbow' must hold one positive"
    ):
        Robot.from_mjcf(xml, "ee")


# -- errors -------------------------------------------------------------------------------------

_C = np.cos(np.pi / 4)
_GOOD = {
    "axes": [(0, 0, 1), (_C, _C, 0), (1, 0, 0)],
    "points": [(0, 0, 0), (0, 0, 0.3), None],
    "home": np.eye(4),
    "lower": [-1, -1, 0],
    "upper": [1, 1, 0.2],
    "joint_types": ["revolute", "revolute", "prismatic"],
}


def _with(**changes):
    return {**_GOOD, **changes}


def test_good_arguments_build():
    assert Robot.from_screws(**_GOOD).n == 3


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        (_with(axes=[(0, 0, 1), (0, 0, 0), (1, 0, 0)]), InvalidRobotError, "'j1' has a zero axis"),
        (
            _with(axes=[(0, 0, 1), (1, 1, 0), (1, 0, 0)]),
            InvalidRobotError,
            "'j1' axis .* norm 1.41",
        ),
        (
            _with(points=[(0, 0, 0), None, None]),
            InvalidRobotError,
            "revolute joint 'j1' needs a point",
        ),
        (
            _with(points=[(0, 0, 0), (np.nan, 0, 0), None]),
            InvalidRobotError,
            "revolute joint 'j1' needs a point",
        ),
        (_with(home=np.diag([1, 1, 2, 1])), InvalidTransformError, "home rotation block"),
        (_with(home=np.eye(3)), InvalidTransformError, r"home must have shape \(4, 4\)"),
        (_with(lower=[-1, 2, 0]), InvalidRobotError, "'j1': lower limit 2 > upper limit 1"),
        (_with(lower=[-1, -1]), InvalidRobotError, "different lengths: .*lower 2"),
        (_with(names=["a", "b"]), InvalidRobotError, "different lengths: .*names 2"),
        (
            _with(joint_types=["revolute", "ball", "prismatic"]),
            UnknownChoiceError,
            "unknown type of joint 'j1' 'ball'; valid choices: prismatic, revolute",
        ),
        (_with(names=["a", "a", "b"]), InvalidRobotError, "distinct"),
        (
            _with(velocity_limits=[1, 0, 1]),
            InvalidRobotError,
            r"velocity_limits\[1\] \(joint 'j1'\) must be a positive number in \[1e-06, 1e\+06\]",
        ),
        (
            _with(velocity_limits=[1, 1e-320, 1]),  # MuJoCo's numeric would read it as 0
            InvalidRobotError,
            r"velocity_limits\[1\] \(joint 'j1'\) must be a positive number",
        ),
        (
            _with(acceleration_limits=[1, 1, -2]),
            InvalidRobotError,
            r"acceleration_limits\[2\] \(joint 'j2'\) must be a positive number .* got -2",
        ),
        (_with(link_radius="0.05"), InvalidRobotError, "link_radius must be a positive number"),
        (_with(link_radius=1e300), InvalidRobotError, "link_radius must be at most 1 m"),
        (_with(model_name=5), InvalidRobotError, "model_name must be a non-empty string, got 5"),
        (
            _with(points=[(0, 0, 0), (1e300, 0, 0), None]),
            InvalidRobotError,
            r"points must lie within 1e\+06 m of the origin",
        ),
        (
            _with(home=[[1, 0, 0, 1e300], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
            InvalidRobotError,
            "home's position must lie within",
        ),
        (
            _with(lower=[0.5, 0.2, 0.1], upper=[0.5, 0.2, 0.1]),
            InvalidRobotError,
            "every joint is locked",
        ),
        (_with(acceleration_limits=[1, 1]), InvalidRobotError, "acceleration_limits 2"),
        (_with(upper=[1, 1, np.inf]), ValueError, "upper contains NaN or inf"),
        (_with(axes=[], points=[], lower=[], upper=[], joint_types=[]), InvalidRobotError, "empty"),
    ],
)
def test_from_screws_refuses_bad_input(kwargs, error, message):
    with pytest.raises(error, match=message):
        Robot.from_screws(**kwargs)


def test_a_locked_joint_stays_at_its_value_and_is_no_joint_of_the_robot():
    locked = Robot.from_screws(**_with(lower=[-1, 0.5, 0], upper=[1, 0.5, 0.2]))
    free = Robot.from_screws(**_GOOD)
    assert locked.n == 2 and locked.names == ("j0", "j2")
    np.testing.assert_array_equal(locked.lower, [-1, 0])
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = rng.uniform(locked.lower, locked.upper)
        T = free.fk([q[0], 0.5, q[1]])
        np.testing.assert_allclose(locked.fk(q), T, atol=1e-12)
    res = sq.plan(locked, [0.0, 0.05], locked.fk([0.6, 0.15]))
    assert res.success and res.q.shape[1] == 2
    np.testing.assert_allclose(
        locked.fk(res.q[-1])[:3, 3], locked.fk([0.6, 0.15])[:3, 3], atol=1e-4
    )
    copy = pickle.loads(pickle.dumps(locked))
    assert copy.names == locked.names
    np.testing.assert_array_equal(copy.fk([0.3, 0.1]), locked.fk([0.3, 0.1]))


def test_axis_within_tolerance_is_normalised():
    robot = Robot.from_screws(**_with(axes=[(0, 0, 1 + 1e-9), (_C, _C, 0), (1, 0, 0)]))
    np.testing.assert_allclose(np.linalg.norm(robot.model.jnt_axis[0]), 1.0, atol=1e-15)


def test_from_mjcf_without_the_site_lists_the_sites():
    with pytest.raises(UnknownChoiceError, match="'hand'; valid choices: ee, handle"):
        Robot.from_mjcf(_arm_with_door_xml(), "hand")


def test_from_mjcf_refuses_bad_models(tmp_path):
    with pytest.raises(InvalidRobotError, match=r"MuJoCo cannot parse the MJCF text: .*XML"):
        Robot.from_mjcf("<mujoco><worldbody>", "ee")
    broken = tmp_path / "broken.xml"
    broken.write_text(
        "<mujoco><worldbody><body><joint axis='0 0 0'/><geom size='.1'/>"
        "<site name='ee'/></body></worldbody></mujoco>"
    )
    with pytest.raises(InvalidRobotError, match=r"MuJoCo cannot compile the model: .*axis"):
        Robot.from_mjcf(broken, "ee")
    with pytest.raises(InvalidRobotError, match="does not exist"):
        Robot.from_mjcf(tmp_path / "missing.xml", "ee")
    no_sites = "<mujoco><worldbody><body><joint/><geom size='.1'/></body></worldbody></mujoco>"
    with pytest.raises(InvalidRobotError, match="no named site or body"):
        Robot.from_mjcf(no_sites, "ee")


def test_from_mjcf_refuses_bad_joint_choices():
    xml = _arm_with_door_xml()
    with pytest.raises(UnknownChoiceError, match="'c'; valid choices: a, b, door"):
        Robot.from_mjcf(xml, "ee", joints=["a", "c"])
    with pytest.raises(InvalidRobotError, match="joint 'door' does not move site 'ee'"):
        Robot.from_mjcf(xml, "ee", joints=["a", "door"])
    with pytest.raises(InvalidRobotError, match="duplicates"):
        Robot.from_mjcf(xml, "ee", joints=["a", "a"])
    unlimited_slide = xml.replace(
        '<joint name="b" axis="0 1 0" range="-2 2"/>', '<joint name="b" type="slide" axis="0 1 0"/>'
    )
    with pytest.raises(InvalidRobotError, match="slide joint 'b' has no range"):
        Robot.from_mjcf(unlimited_slide, "ee")
    fixed = "<mujoco><worldbody><site name='ee'/></worldbody></mujoco>"
    with pytest.raises(InvalidRobotError, match="not moved by any hinge or slide joint"):
        Robot.from_mjcf(fixed, "ee")
