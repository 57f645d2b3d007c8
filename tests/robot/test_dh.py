"""Tests of sclerp_qp.robot.dh: the screw description of a DH table reproduces the DH product."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sclerp_qp.errors import InvalidInputError, InvalidRobotError, UnknownChoiceError
from sclerp_qp.robot.dh import DHRow, dh_to_screws, dh_transform
from sclerp_qp.robot.robot import Robot


def standard_link(a, alpha, d, theta):
    """Spong's closed-form standard DH link transform."""
    ct, st_, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st_ * ca, st_ * sa, a * ct],
            [st_, ct * ca, -ct * sa, a * st_],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def modified_link(a, alpha, d, theta):
    """Craig's closed-form modified DH link transform (a, alpha of the previous link)."""
    ct, st_, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st_, 0.0, a],
            [st_ * ca, ct * ca, -sa, -sa * d],
            [st_ * sa, ct * sa, ca, ca * d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def dh_product(rows, convention, types, q, tool):
    """T_0n(q) T_tool: the joint value adds to theta (revolute) or d (prismatic)."""
    link = standard_link if convention == "standard" else modified_link
    T = np.eye(4)
    for (a, alpha, d, theta), kind, qi in zip(rows, types, q, strict=True):
        if kind == "revolute":
            T = T @ link(a, alpha, d, theta + qi)
        else:
            T = T @ link(a, alpha, d + qi, theta)
    return T @ tool


def _random_table(seed, n):
    rng = np.random.default_rng(seed)
    rows = np.column_stack(
        [
            rng.uniform(-0.5, 0.5, n),
            rng.choice([0, np.pi / 2, -np.pi / 2, rng.uniform(-3, 3)], n),
            rng.uniform(-0.5, 0.5, n),
            rng.uniform(-3, 3, n),
        ]
    )
    types = tuple(rng.choice(["revolute", "revolute", "prismatic"], n))
    return rows, types


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_dh_transform_equals_closed_form(convention):
    link = standard_link if convention == "standard" else modified_link
    row = DHRow(a=0.3, alpha=0.7, d=-0.2, theta=1.1)
    np.testing.assert_allclose(dh_transform(row, convention), link(*row), atol=1e-15)


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 7),
    convention=st.sampled_from(["standard", "modified"]),
)
def test_screw_chain_reproduces_the_dh_product(seed, n, convention):
    rows, types = _random_table(seed, n)
    tool = standard_link(0.0, 0.3, 0.1, -0.4)
    chain = dh_to_screws(rows, convention, types, tool=tool)
    np.testing.assert_allclose(np.linalg.norm(chain.axes, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(chain.home, dh_product(rows, convention, types, np.zeros(n), tool))
    robot = Robot.from_screws(
        chain.axes, chain.points, chain.home, [-4] * n, [4] * n, joint_types=chain.joint_types
    )
    rng = np.random.default_rng(seed)
    for _ in range(4):
        q = rng.uniform(-3, 3, n)
        np.testing.assert_allclose(
            robot.fk(q), dh_product(rows, convention, types, q, tool), atol=1e-10
        )


def test_rows_may_be_dhrows_or_plain_sequences():
    a = dh_to_screws([DHRow(0.1, 0.2, 0.3), DHRow(0.4, 0.5, 0.6, 0.7)])
    b = dh_to_screws([(0.1, 0.2, 0.3, 0.0), (0.4, 0.5, 0.6, 0.7)])
    np.testing.assert_array_equal(a.home, b.home)
    assert a.joint_types == ("revolute", "revolute")


def test_bad_dh_input_is_refused():
    rows = [(0.1, 0.0, 0.2, 0.0)]
    with pytest.raises(UnknownChoiceError, match="'craig'; valid choices: modified, standard"):
        dh_to_screws(rows, "craig")
    with pytest.raises(UnknownChoiceError, match="'craig'; valid choices: modified, standard"):
        dh_transform(rows[0], "craig")
    with pytest.raises(InvalidInputError, match=r"rows must have shape \(k, 4\)"):
        dh_to_screws([(0.1, 0.0, 0.2)])
    with pytest.raises(InvalidRobotError, match="1 rows, 2 joint types"):
        dh_to_screws(rows, joint_types=["revolute", "revolute"])
    with pytest.raises(UnknownChoiceError, match="type of joint 0 'screw'"):
        dh_to_screws(rows, joint_types=["screw"])
    with pytest.raises(InvalidInputError, match="tool"):
        dh_to_screws(rows, tool=np.diag([2.0, 1, 1, 1]))
