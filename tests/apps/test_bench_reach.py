"""Smoke test of sclerp_qp.apps.bench.reach: pressed goals, a quick run, its table and record."""

import json

import numpy as np
import pytest

from sclerp_qp import robots
from sclerp_qp.apps.bench import reach
from sclerp_qp.errors import InvalidInputError


def test_pressed_goals_are_inside_the_limits_with_the_drawn_joints_on_them():
    robot = robots.panda()
    for i in range(20):
        q_start, q_goal, k = reach.pressed_goal(robot, "panda", i)
        assert 1 <= k <= reach.MOST_PRESSED
        assert np.all(q_goal >= robot.lower) and np.all(q_goal <= robot.upper)
        on_limit = (q_goal == robot.lower) | (q_goal == robot.upper)
        assert on_limit.sum() == k
        assert np.all(q_start >= robot.lower) and np.all(q_start <= robot.upper)
    again = reach.pressed_goal(robot, "panda", 3)
    np.testing.assert_array_equal(again[1], reach.pressed_goal(robot, "panda", 3)[1])


def test_no_cases_is_an_error_naming_the_count(tmp_path):
    with pytest.raises(InvalidInputError, match="cases must be >= 1, got 0"):
        reach.run(out_dir=tmp_path, cases=0)
    assert not list(tmp_path.iterdir())


def test_quick_run_finds_every_goal_and_writes_its_table(tmp_path, capsys):
    table = reach.run(out_dir=tmp_path, quick=True)
    md = (tmp_path / "bench_reach.md").read_text(encoding="utf-8")
    record = json.loads((tmp_path / "bench_reach.json").read_text(encoding="utf-8"))
    assert table in md and table in capsys.readouterr().out
    assert record["command"] == "sclerp-qp bench reach --quick"
    rows = record["rows"]
    assert [r["arm"] for r in rows] == list(reach.ARMS)
    for r in rows:
        assert r["goals"] == reach.QUICK_CASES
        assert r["found"] + r["missed"] + r["wrong"] == r["goals"]
        assert r["wrong"] == 0 and r["missed"] == 0, r
    assert record["misses"] == []
    assert "0 of 40 goals missed" in md
