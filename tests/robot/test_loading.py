"""Model files as users write them: angle units, bad ranges, .mjcf, kinematics-only bodies."""

from __future__ import annotations

import math
import pickle
import warnings

import numpy as np
import pytest

from sclerp_qp import Robot, robots
from sclerp_qp.errors import AssumedLimitsWarning, InvalidRobotError


def _arm(joint: str, compiler: str = "", inertial: bool = True) -> str:
    geom = '<geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>' if inertial else ""
    return f"""<mujoco>{compiler}<worldbody><body name="link">
      <joint name="j" type="hinge" axis="0 0 1" {joint}/>{geom}
      <body name="tip" pos="0.3 0 0"><joint name="k" type="hinge" axis="0 0 1" range="-90 90"/>
      {geom}<site name="ee" pos="0.3 0 0"/></body></body></worldbody></mujoco>"""


@pytest.mark.parametrize("compiler", ["", '<compiler angle="degree"/>'])
def test_a_hinge_without_range_gets_a_full_turn_in_degree_files(compiler):
    arm = Robot.from_mjcf(_arm("", compiler), "ee")
    assert arm.lower[0] == pytest.approx(-2.0 * math.pi)
    assert arm.upper[0] == pytest.approx(2.0 * math.pi)
    assert arm.upper[1] == pytest.approx(math.pi / 2)


def test_a_hinge_without_range_gets_a_full_turn_in_radian_files():
    text = _arm("", '<compiler angle="radian"/>').replace('range="-90 90"', 'range="-1 1"')
    arm = Robot.from_mjcf(text, "ee")
    assert arm.lower[0] == pytest.approx(-2.0 * math.pi)
    assert arm.upper[1] == pytest.approx(1.0)
    assert Robot.from_mjcf(arm.to_mjcf(), "ee").upper[0] == pytest.approx(2.0 * math.pi)


def test_a_range_with_lower_above_upper_is_refused():
    with pytest.raises(InvalidRobotError, match=r"joint 'j': range=\"2 -2\" has lower > upper"):
        Robot.from_mjcf(_arm('range="2 -2"'), "ee")


def test_radian_looking_ranges_in_a_degree_file_warn():
    text = _arm('range="-1.5 1.5"').replace('range="-90 90"', 'range="-2 2"')
    with pytest.warns(UserWarning, match=r'read as degrees; add <compiler angle="radian"/>'):
        arm = Robot.from_mjcf(text, "ee")
    assert arm.upper[0] == pytest.approx(math.radians(1.5))


def test_degree_ranges_do_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.simplefilter("ignore", AssumedLimitsWarning)  # the model has no speed limits
        Robot.from_mjcf(_arm('range="-120 120"'), "ee")


def test_limits_beyond_the_bound_are_refused():
    text = _arm('range="-1e300 1e300"', '<compiler angle="radian"/>')
    with pytest.raises(InvalidRobotError, match=r"joint 'j': limits .* exceed"):
        Robot.from_mjcf(text, "ee")


def test_mjcf_files_load_like_xml_files(tmp_path):
    mesh_dir = tmp_path / "meshes"
    mesh_dir.mkdir()
    (mesh_dir / "tet.obj").write_text(
        "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
    )
    text = _arm('range="-90 90"', '<compiler meshdir="meshes"/>').replace(
        "<worldbody>", '<asset><mesh name="tet" file="tet.obj"/></asset><worldbody>'
    )
    text = text.replace("</body></body>", '<geom type="mesh" mesh="tet"/></body></body>')
    for suffix in (".mjcf", ".xml"):
        path = tmp_path / f"arm{suffix}"
        path.write_text(text)
        arm = Robot.from_mjcf(path, "ee")
        assert arm.n == 2
        assert arm.upper[0] == pytest.approx(math.pi / 2)


def test_a_kinematics_only_model_is_given_a_small_inertia():
    with pytest.warns(UserWarning, match="without mass or inertia"):
        arm = Robot.from_mjcf(_arm('range="-90 90"', inertial=False), "ee")
    np.testing.assert_allclose(arm.fk([0.0, 0.0])[:3, 3], [0.6, 0.0, 0.0], atol=1e-12)


def test_a_kinematics_only_urdf_loads(tmp_path):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(
        """<robot name="a"><link name="base"/><link name="l1"/><link name="l2"/>
        <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
          <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
        <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
          <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>
          <limit lower="-2" upper="2" effort="1" velocity="1"/></joint></robot>"""
    )
    with pytest.warns(UserWarning, match="without mass or inertia"):
        arm = Robot.from_mjcf(urdf, "l2")
    np.testing.assert_allclose(arm.upper, [1.0, 2.0])


def _screws(**kwargs):
    home = np.eye(4)
    home[0, 3] = 0.6
    args = dict(
        axes=[[0, 0, 1], [0, 0, 1]],
        points=[[0, 0, 0], [0.3, 0, 0]],
        home=home,
        lower=[-1, -1],
        upper=[1, 1],
    )
    args.update(kwargs)
    return Robot.from_screws(**args)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"lower": [-1.7e308, -1], "upper": [1.7e308, 1]}, r"limits .* exceed"),
        ({"names": "ab"}, "names must be a list of strings"),
        ({"joint_types": "revolute"}, "joint_types must be a list of strings"),
        ({"lower": [True, -1]}, "lower must be numeric"),
    ],
)
def test_from_screws_refuses(kwargs, match):
    with pytest.raises(InvalidRobotError if "numeric" not in match else ValueError, match=match):
        _screws(**kwargs)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((None,), "ee_site must be a site or body name"),
        ((3,), "ee_site must be a site or body name"),
        (("ee", "j"), "joints must be a list of joint names"),
        (("ee", [3]), "joints must be a list of joint names"),
    ],
)
def test_from_mjcf_refuses_names_that_are_not_strings(args, match):
    with pytest.raises(InvalidRobotError, match=match):
        Robot.from_mjcf(_arm('range="-90 90"'), *args)


@pytest.mark.parametrize("source", [None, 3, b"<mujoco/>"])
def test_from_mjcf_refuses_a_source_that_is_no_path_or_text(source):
    with pytest.raises(InvalidRobotError, match="path_or_xml must be a file path or MJCF text"):
        Robot.from_mjcf(source, "ee")


def test_a_model_without_speed_limits_warns_once_naming_the_joints_and_keeps_them():
    text = _arm('range="-1 1"', '<compiler angle="radian"/>')
    with pytest.warns(AssumedLimitsWarning, match=r"no speed limit for j, k: 3\.142 rad/s") as got:
        arm = Robot.from_mjcf(text, "ee")
    assert len(got) == 1 and "no acceleration limit for j, k" in str(got[0].message)
    assert arm.assumed_limits == (("j", "k"), ("j", "k"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert pickle.loads(pickle.dumps(arm)).assumed_limits == arm.assumed_limits  # no warning
    given = text.replace(
        "<worldbody>",
        '<custom><numeric name="velocity_limit/j" data="2"/></custom><worldbody>',
    )
    with pytest.warns(AssumedLimitsWarning, match=r"no speed limit for k:"):
        assert Robot.from_mjcf(given, "ee").assumed_limits.velocity == ("k",)


def test_the_bundled_arms_assume_no_limits():
    for name in robots.BUNDLED:
        assert robots.get(name).assumed_limits == ((), ())


@pytest.mark.parametrize(("home", "expected"), [("0.4 -0.3", [0.4, -0.3]), ("3 0", [0.0, 0.0])])
def test_a_home_keyframe_inside_the_limits_is_the_home_configuration(home, expected):
    text = _arm('range="-1 1"', '<compiler angle="radian"/>').replace(
        "</mujoco>", f'<keyframe><key name="home" qpos="{home}"/></keyframe></mujoco>'
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AssumedLimitsWarning)
        arm = Robot.from_mjcf(text, "ee")
    np.testing.assert_array_equal(arm.q_home, expected)  # 3 rad lies outside j's range: qpos0
