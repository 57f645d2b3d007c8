"""Tests for sclerp_qp.planning.diagnostics.reach: the batched search finds what the sequential
one finds, and what it calls reached is reached by robot.fk."""

from __future__ import annotations

import numpy as np
import pytest

from sclerp_qp import robots
from sclerp_qp.apps.bench.cases import make_cases
from sclerp_qp.geometry.screw import ScrewMotion
from sclerp_qp.geometry.so3 import rotation_angle
from sclerp_qp.planning.diagnostics import reach

TOL = (1e-4, 1e-3)


def _case(arm: str, index: int):
    """A global bench case and a joint-space line of rows inside the limits from its start to
    its goal configuration (what the screw's poses are compared with)."""
    robot = robots.get(arm)
    case = make_cases(robot, arm, "global", index + 1)[index]
    rows = np.linspace(case.q_start, case.q_goal, 40)
    return robot, ScrewMotion.between(robot.fk(case.q_start), case.T_goal), rows


@pytest.mark.parametrize(("arm", "index"), [("scara", 7), ("panda", 4)])
def test_the_batched_search_reaches_every_pose_the_sequential_one_reaches(arm, index):
    robot, motion, rows = _case(arm, index)
    rng = np.random.default_rng
    old = reach.reach_by_tau(robot, motion, rows, rng(0), *TOL, batched=False)
    new = reach.reach_by_tau(robot, motion, rows, rng(0), *TOL, batched=True)
    assert [f.tau for f in old] == [f.tau for f in new]
    assert all(g.reached for f, g in zip(old, new, strict=True) if f.reached)
    assert not all(f.reached for f in new)  # the screw does leave the reach here
    d_old = max(f.closest.error for f in old if not f.reached)
    d_new = max(f.closest.error for f in new if not f.reached)
    assert d_new <= d_old + 1e-6
    forced = reach.screw_reach(robot, motion, rows, rng(0), *TOL)
    assert forced is not None and forced.distance == pytest.approx(d_new)


def test_what_the_batched_search_calls_reached_is_reached_by_fk():
    robot, motion, rows = _case("scara", 1)
    found = reach.reach_by_tau(robot, motion, rows, np.random.default_rng(1), *TOL, batched=True)
    assert any(f.reached for f in found) and not all(f.reached for f in found)
    for f in found:
        T, T_tau = robot.fk(f.closest.q), motion.at(f.tau)
        position = np.linalg.norm(T[:3, 3] - T_tau[:3, 3])
        orientation = rotation_angle(T[:3, :3].T @ T_tau[:3, :3])
        assert f.closest.position_error == pytest.approx(position, abs=1e-12)
        assert f.closest.orientation_error == pytest.approx(orientation, abs=1e-12)
        assert f.reached == (position <= TOL[0] and orientation <= TOL[1])
        assert np.all(f.closest.q >= robot.lower) and np.all(f.closest.q <= robot.upper)


def test_a_robot_without_a_product_of_exponentials_takes_the_sequential_search(monkeypatch):
    robot, motion, rows = _case("scara", 1)
    sequential = reach.reach_by_tau(
        robot, motion, rows, np.random.default_rng(2), *TOL, batched=False
    )
    monkeypatch.setattr(reach, "poe_chain", lambda robot: None)
    forced = reach.screw_reach(robot, motion, rows, np.random.default_rng(2), *TOL)
    missed = [f for f in sequential if not f.reached]
    assert forced is not None
    assert forced.tau_range == (missed[0].tau, missed[-1].tau)
    assert forced.distance == max(f.closest.error for f in missed)
    with pytest.raises(ValueError, match="product-of-exponentials"):
        reach.reach_by_tau(robot, motion, rows, np.random.default_rng(2), *TOL, batched=True)


def test_a_pose_on_the_path_is_reached_by_its_row():
    robot = robots.baxter()
    q = np.array([0.3, -0.5, 0.2, 1.2, 0.1, 0.4, 0.0])
    rows = np.linspace(q, q + 0.1, 30)
    motion = ScrewMotion.between(robot.fk(rows[0]), robot.fk(rows[-1]))
    found = reach.reach_by_tau(robot, motion, rows, np.random.default_rng(0), *TOL)
    assert found[0].reached and found[-1].reached
    np.testing.assert_array_equal(found[0].closest.q, rows[0])
