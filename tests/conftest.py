"""Shared test set-up: a deterministic hypothesis profile, and the bundled robots."""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, settings

import sclerp_qp as sq

# Every run (the README's `pytest`, CI) draws the same examples and keeps no example database,
# so its outcome neither flakes nor replays a failure from an earlier run. HYPOTHESIS_PROFILE=
# default draws fresh random examples instead (to hunt for new failures).
settings.register_profile(
    "ci",
    derandomize=True,
    database=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(scope="session")
def baxter() -> sq.Robot:
    """The seed's Baxter arm, shared by every test that only reads it."""
    return sq.robots.baxter()


class CountingRow:
    """A row QP that counts its solves (as a plan's budget does)."""

    def __init__(self, row) -> None:
        self.row, self.solves = row, 0

    def solve(self, *args):
        self.solves += 1
        return self.row.solve(*args)

    def inequalities(self, q):
        return self.row.inequalities(q)


@pytest.fixture(scope="session")
def counting_row():
    """:class:`CountingRow`: wrap a row QP to count its solves."""
    return CountingRow
