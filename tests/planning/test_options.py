"""Tests of PlanOptions' validation of the fields a user sets for an honest repair."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sclerp_qp as sq


@pytest.mark.parametrize(
    ("value", "match"),
    [
        (0.01, r"max_deviation must be None or \(metres, radians\), got 0.01"),
        ("0.01,0.1", r"max_deviation must be None or \(metres, radians\)"),
        ((0.01, 0.1, 0.2), r"max_deviation must be None or \(metres, radians\)"),
        ((0.01, math.nan), r"max_deviation must be None or \(metres, radians\)"),
        ((True, 0.1), r"max_deviation must be None or \(metres, radians\)"),
        ((1e-5, 0.1), r"max_deviation 1e-05 m is below position_tolerance = 0.0001"),
        ((0.01, 1e-4), r"max_deviation 0.0001 rad is below orientation_tolerance = 0.001"),
        ((-1.0, 0.1), r"max_deviation -1.0 m is below position_tolerance"),
    ],
)
def test_max_deviation_is_validated_naming_the_field(value, match):
    with pytest.raises(sq.InvalidInputError, match=match):
        sq.PlanOptions(max_deviation=value).validated()


def test_max_deviation_takes_a_pair_and_infinity_for_no_bound():
    for value in (None, (0.01, 0.1), [0.01, math.inf], (np.float64(0.002), 0.5)):
        assert sq.PlanOptions(max_deviation=value).validated().max_deviation == value


@pytest.mark.parametrize("value", [-1e-3, 0.051, math.inf, math.nan, "2mm", True])
def test_safety_margin_is_validated_within_its_limits(value):
    with pytest.raises(sq.InvalidInputError, match="safety_margin"):
        sq.PlanOptions(safety_margin=value).validated()


def test_safety_margin_default_is_the_rows_margin_and_its_range_is_open_to_users():
    from sclerp_qp.ik.collision import MAX_SAFETY_MARGIN, SAFETY_MARGIN

    assert sq.PlanOptions().safety_margin == SAFETY_MARGIN == 0.002
    for value in (0.0, 0.0005, MAX_SAFETY_MARGIN):
        assert sq.PlanOptions(safety_margin=value).validated().safety_margin == value


def test_a_large_clearance_with_a_margin_plans_instead_of_refusing_the_watch_distance(baxter):
    """The rows watch pairs out to 0.1 m; a clearance near that widens the watch."""
    q0 = np.array([0.3, -0.5, 0.2, 1.2, 0.1, 0.4, 0.0])
    far = sq.Sphere((2.0, 2.0, 2.0), 0.05)
    res = sq.plan(baxter, q0, baxter.fk(q0 + 0.05), obstacles=[far], clearance=0.099)
    assert res.success and res.min_clearance > 0.099
