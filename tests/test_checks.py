"""Tests for sclerp_qp._checks: every bad input raises with a message naming the problem."""

import numpy as np
import pytest

from sclerp_qp._checks import (
    as_transform,
    as_transforms,
    as_vector,
    check_fraction,
    check_int,
    check_positive,
    check_real,
    shown,
)
from sclerp_qp.errors import InvalidInputError, InvalidTransformError


def test_rigid_transform_passes_and_is_copied():
    T = np.eye(4)
    out = as_transform(T)
    out[0, 3] = 1.0
    assert T[0, 3] == 0.0


@pytest.mark.parametrize(
    ("T", "match"),
    [
        (np.diag([1.0, 1.0, -1.0, 1.0]), "det"),
        (np.diag([2.0, 1.0, 1.0, 1.0]), "orthonormal"),
        (np.vstack([np.eye(4)[:3], [[0.0, 0.0, 1.0, 1.0]]]), "last row"),
        (np.full((4, 4), np.nan), "NaN"),
        (np.eye(3), "shape"),
    ],
)
def test_bad_transform_names_problem(T, match):
    with pytest.raises(InvalidTransformError, match=match):
        as_transform(T, "T_goal")
    with pytest.raises(ValueError, match="T_goal"):
        as_transform(T, "T_goal")


def test_batch_names_index():
    T = np.stack([np.eye(4), np.diag([1.0, 1.0, -1.0, 1.0])])
    with pytest.raises(InvalidTransformError, match=r"T\[1\]"):
        as_transforms(T)


def test_vector_length_and_finiteness():
    assert as_vector(3.0, 1, "x").shape == (1,)
    with pytest.raises(InvalidInputError, match="3 entries"):
        as_vector([1.0, 2.0], 3, "q")
    with pytest.raises(InvalidInputError, match="NaN"):
        as_vector([1.0, np.inf], 2, "q")
    with pytest.raises(InvalidInputError, match="numeric"):
        as_vector(["a", object()], 2, "q")


HUGE = 10**400
"""An integer no float holds: ``float(HUGE)`` raises OverflowError."""


@pytest.mark.parametrize(
    ("check", "match"),
    [
        (lambda x: check_real(x, "clearance"), "clearance must be a finite real number"),
        (lambda x: check_positive(x, "max_step"), "max_step must be a positive number"),
        (lambda x: check_fraction(x, "velocity_scale"), r"velocity_scale must be in \(0, 1\]"),
        (lambda x: check_int(x, "seed", 0, 10), r"seed must be an integer in \[0, 10\]"),
        (lambda x: as_vector([x, 0.0], 2, "q_start"), "q_start holds an integer too large"),
        (
            lambda x: as_transform([[1, 0, 0, x], *np.eye(4)[1:].tolist()], "T"),
            "T holds an integer",
        ),
    ],
)
def test_an_integer_too_large_for_a_float_is_refused_by_name(check, match):
    with pytest.raises(InvalidInputError, match=match) as info:
        check(HUGE)
    assert len(str(info.value)) < 200  # the 401 digits are not printed


def test_messages_show_numpy_scalars_as_numbers():
    with pytest.raises(InvalidInputError, match=r"got 0\.0$"):
        check_positive(np.float64(0.0), "max_step")
    assert shown(np.int64(3)) == "3" and shown(HUGE) == "an integer of 401 digits"


def test_check_int_names_its_maximum():
    assert check_int(10, "waypoints", 2, 10) == 10
    with pytest.raises(
        InvalidInputError, match=r"waypoints must be an integer in \[2, 10\], got 11"
    ):
        check_int(11, "waypoints", 2, 10)
    with pytest.raises(InvalidInputError, match=r"got 2\.5"):
        check_int(2.5, "intervals", 2)
