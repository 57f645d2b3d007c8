"""Tests for sclerp_qp._checks: every bad input raises with a message naming the problem."""

import numpy as np
import pytest

from sclerp_qp._checks import as_transform, as_transforms, as_vector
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
