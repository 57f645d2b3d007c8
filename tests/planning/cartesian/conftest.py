"""The TORM Panda and problems, shared by the Cartesian-path tests."""

from __future__ import annotations

import pytest

import sclerp_qp as sq
from sclerp_qp.apps.torm import TormProblem, torm_problem, torm_robot


@pytest.fixture(scope="session")
def torm_panda() -> sq.Robot:
    """The TORM problems' Panda (Menagerie kinematics, jrl's capsules)."""
    return torm_robot()


@pytest.fixture(scope="session")
def one_cube() -> TormProblem:
    """TORM's 1cube problem."""
    return torm_problem("1cube")
