"""Tests of sclerp_qp.robot.mjcf: numbers written for MJCF attributes."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sclerp_qp.robot.mjcf import mjcf_numbers


@settings(max_examples=50, deadline=None)
@given(x=st.floats(-1e6, 1e6, allow_nan=False))
def test_mjcf_numbers_round_trip_within_one_ulp(x):
    text = mjcf_numbers(x)
    if abs(x) < 1e-15:
        assert text == "0"
    else:
        assert abs(float(text) - x) <= np.spacing(abs(x))


def test_mjcf_numbers_are_short_and_exact_where_it_matters():
    assert mjcf_numbers([0.27035 - 0.069 - 0.010, 1.0, -0.0, 2 * np.pi]) == (
        "0.19135 1 0 6.283185307179586"
    )
