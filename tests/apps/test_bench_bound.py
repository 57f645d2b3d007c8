"""sclerp_qp.apps.bench.bound: the SCARA's certified lower bound on the forced deviation."""

import json
import math

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.apps.bench import bound
from sclerp_qp.errors import InvalidInputError
from sclerp_qp.planning.evaluate import evaluate_path
from sclerp_qp.robot.bundled import SCARA_LINKS


@pytest.fixture(scope="module")
def scara() -> sq.Robot:
    return sq.robots.scara()


def _elbow_up(x: float, y: float) -> tuple[float, float]:
    """The two-link inverse kinematics of the plane point (x, y), elbow angle positive."""
    a1, a2 = SCARA_LINKS
    q2 = math.acos((x * x + y * y - a1 * a1 - a2 * a2) / (2 * a1 * a2))
    return math.atan2(y, x) - math.atan2(a2 * math.sin(q2), a1 + a2 * math.cos(q2)), q2


def test_a_screw_through_the_inner_hole_is_bounded_by_the_hole_radius(scara):
    # The elbow's limit (2.5 rad) leaves a hole of radius r_min around the shoulder axis; the
    # straight screw x = 0.1 from y = 0.45 to y = -0.45 passes it at r = 0.1, so every path must
    # leave the screw by r_min - 0.1 (about 0.11 m) where it crosses y = 0.
    a1, a2 = SCARA_LINKS
    r_min = math.sqrt(a1 * a1 + a2 * a2 + 2 * a1 * a2 * math.cos(scara.upper[1]))
    forced = r_min - 0.1
    q_start = np.array([*_elbow_up(0.1, 0.45), 0.05, 0.0])
    T_start = scara.fk(q_start)
    T_goal = T_start.copy()
    T_goal[1, 3] = -0.45
    b = bound.planar_bound(scara, q_start, T_goal)
    assert forced - 2 * b.slack <= b.bound <= forced
    res = sq.plan(scara, q_start, T_goal)
    assert res.success
    dev = evaluate_path(scara, res.q, T_start, T_goal).max_deviation_position
    assert b.bound <= dev <= forced + 5e-3


def test_a_move_on_screw_has_a_bound_of_zero(scara):
    q_start = np.array([0.3, 1.0, 0.05, 0.2])
    q_goal = np.array([0.5, 1.2, 0.10, 0.4])
    b = bound.planar_bound(scara, q_start, scara.fk(q_goal))
    assert b.bound == 0.0
    assert 0.0 <= b.bottleneck <= b.slack


def test_another_robot_or_too_few_cells_is_an_error_naming_it(scara):
    panda = sq.robots.panda()
    with pytest.raises(InvalidInputError, match="needs the bundled SCARA"):
        bound.planar_bound(panda, np.zeros(7), np.eye(4))
    with pytest.raises(InvalidInputError, match="cells must be >= 3, got 2"):
        bound.planar_bound(scara, np.zeros(4), np.eye(4), cells=2)


@pytest.mark.slow
def test_quick_run_never_beats_the_bound_and_writes_its_table(tmp_path, capsys):
    table = bound.run(out_dir=tmp_path, quick=True)
    md = (tmp_path / "bench_bound.md").read_text(encoding="utf-8")
    record = json.loads((tmp_path / "bench_bound.json").read_text(encoding="utf-8"))
    assert table in md and table in capsys.readouterr().out
    assert record["command"] == "sclerp-qp bench bound --quick"
    rows = record["rows"]
    assert [r["case"] for r in rows] == list(range(bound.QUICK_CASES))
    for r in rows:
        assert 0.0 <= r["bound"] <= r["bottleneck"]
        assert r["qp"] >= r["bound"], r
        assert r["mink"] >= r["bound"] or not r["mink_success"], r  # a failure stops short
        assert r["qp_success"], r
