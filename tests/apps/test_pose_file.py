"""Reading waypoint poses from CSV: header, index column, quaternion checks."""

from __future__ import annotations

import numpy as np
import pytest

from sclerp_qp.apps.pose_file import read_poses
from sclerp_qp.errors import InvalidInputError, InvalidQuaternionError


def test_rows_with_header_and_index(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text(",0,1,2,3,4,5,6\n0,0.1,0.2,0.3,1,0,0,0\n1,0.1,0.2,0.4,0.7071068,0.7071068,0,0\n")
    T = read_poses(f)
    assert T.shape == (2, 4, 4)
    assert np.allclose(T[1, :3, 3], [0.1, 0.2, 0.4])
    assert np.allclose(T[1, :3, :3], [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-7)


def test_rows_without_header_are_normalised(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("0,0,0,1.0004,0,0,0\n")
    assert np.allclose(read_poses(f)[0], np.eye(4))


def test_a_non_unit_quaternion_names_its_line(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("x,y,z,qw,qx,qy,qz\n0,0,0,1,0,0,0\n0,0,0,2,0,0,0\n")
    with pytest.raises(InvalidQuaternionError, match="line 3"):
        read_poses(f)


@pytest.mark.parametrize(
    "text, match",
    [("0,0,0,1,0,0\n", "7 numbers"), ("x\n", "no pose rows"), ("0,0,0,1,0,0,0\na,b\n", "line 2")],
)
def test_bad_files(tmp_path, text, match):
    f = tmp_path / "p.csv"
    f.write_text(text)
    with pytest.raises(InvalidInputError, match=match):
        read_poses(f)


def test_a_missing_file(tmp_path):
    with pytest.raises(InvalidInputError, match="cannot read"):
        read_poses(tmp_path / "none.csv")
