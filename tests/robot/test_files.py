"""Tests of robot files: a screw description's values are checked before the robot is built."""

from __future__ import annotations

import json

import pytest

from sclerp_qp.errors import InvalidInputError, InvalidRobotError
from sclerp_qp.robot.files import MAX_LIMIT, load_robot, read_screw_file

ARM = {
    "axes": [[0, 0, 1], [0, 0, 1]],
    "points": [[0, 0, 0], [0.4, 0, 0]],
    "home": [[1, 0, 0, 0.7], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
    "lower": [-2.0, -2.0],
    "upper": [2.0, 2.0],
}


def write(tmp_path, text: str | bytes, name: str = "arm.json"):
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


def test_a_valid_file_loads(tmp_path):
    robot = load_robot(write(tmp_path, json.dumps({**ARM, "link_radius": 0.02})))
    assert robot.n == 2


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"link_radius": "0.04"}, "arm.json: link_radius must be a number (m), got '0.04'"),
        ({"link_radius": [0.04]}, "arm.json: link_radius must be a number (m), got [0.04]"),
        ({"link_radius": True}, "link_radius must be a number"),
        ({"model_name": 123}, "arm.json: model_name must be a non-empty string, got 123"),
        ({"names": ["a", 2]}, "arm.json: names must be a list of strings"),
        ({"lower": "low"}, "arm.json: lower must be a list of numbers, got 'low'"),
        ({"axes": [[0, 0, "z"], [0, 0, 1]]}, "arm.json: axes must be a list of 3-vectors"),
        ({"points": [None, [0.4, 0, "x"]]}, "arm.json: points[1] must be a 3-vector or null"),
        (
            {"lower": [-1.7e308, -1.7e308], "upper": [1.7e308, 1.7e308]},
            f"lower must be finite joint limits of magnitude at most {MAX_LIMIT:g}",
        ),
    ],
)
def test_a_value_of_the_wrong_type_names_the_file_and_key(tmp_path, change, message):
    with pytest.raises(InvalidRobotError, match=None) as info:
        load_robot(write(tmp_path, json.dumps({**ARM, **change})))
    assert message in str(info.value)


def test_an_integer_too_large_for_a_float(tmp_path):
    text = json.dumps(ARM).replace("0.7", "1" + "0" * 400)
    with pytest.raises(InvalidRobotError, match=r"home must be .* an integer too large"):
        load_robot(write(tmp_path, text))


def test_invalid_utf8(tmp_path):
    with pytest.raises(InvalidRobotError, match=r"arm.json is not UTF-8 text \(byte 10: 0xff\)"):
        read_screw_file(write(tmp_path, b'{"axes": "\xff\xfe"}'))


def test_an_mjcf_compile_error_is_one_line(tmp_path):
    bad = write(tmp_path, "<mujoco><worldbody><geom size='x'/></worldbody></mujoco>", "bad.xml")
    with pytest.raises(InvalidRobotError) as info:
        load_robot(bad, "ee")
    assert "\n" not in str(info.value) and "bad format in attribute 'size'" in str(info.value)


def test_messages_name_the_argument_not_the_flag(tmp_path):
    model = write(tmp_path, "<mujoco/>", "arm.xml")
    with pytest.raises(InvalidInputError, match="ee_site is required with the model file"):
        load_robot(model)
    with pytest.raises(InvalidInputError, match="ee_site applies to a model file"):
        load_robot("baxter", "hand")


def test_a_file_nested_too_deeply_is_refused_not_a_recursion_error(tmp_path):
    path = write(tmp_path, '{"axes": ' + "[" * 100_000 + "]" * 100_000 + "}")
    with pytest.raises(InvalidRobotError, match=r"arm\.json nests lists or tables too deeply"):
        load_robot(path)


def test_a_directory_named_like_a_model_file_is_called_a_directory(tmp_path):
    folder = tmp_path / "x.xml"
    folder.mkdir()
    with pytest.raises(InvalidRobotError, match=r"x\.xml' is a directory, not a file"):
        load_robot(folder, "ee")


def test_an_end_effector_a_screw_description_does_not_have_is_refused(tmp_path):
    path = write(tmp_path, json.dumps(ARM))
    assert load_robot(path, "ee").ee_site == "ee"
    with pytest.raises(InvalidInputError, match=r"arm\.json ends at its home pose, site 'ee', not"):
        load_robot(path, "tool0")
