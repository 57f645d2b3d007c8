"""The planner benchmark: its cases, the stock mink loop, and a quick run's output files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sclerp_qp import robots
from sclerp_qp.apps.bench import cases as bench_cases
from sclerp_qp.apps.bench import plan as bench
from sclerp_qp.apps.bench import plan_report, runners, scoring
from sclerp_qp.apps.bench.stock_mink import stock_mink_path
from sclerp_qp.apps.scenes import scene_path
from sclerp_qp.errors import InvalidInputError
from sclerp_qp.planning.evaluate import evaluate_path
from sclerp_qp.robot.robot import Robot


@pytest.mark.parametrize("case_set", bench_cases.SETS)
def test_cases_inside_the_limits_and_a_prefix_of_a_longer_run(case_set: str) -> None:
    robot = robots.get("scara")
    few = bench_cases.make_cases(robot, "scara", case_set, 3)
    more = bench_cases.make_cases(robot, "scara", case_set, 6)
    margin = bench_cases.MARGIN * (robot.upper - robot.lower)
    for a, b in zip(few, more, strict=False):
        np.testing.assert_array_equal(a.q_start, b.q_start)
        np.testing.assert_array_equal(a.T_goal, b.T_goal)
    for case in more:
        assert np.all(case.q_start >= robot.lower + margin - 1e-12)
        assert np.all(case.q_start <= robot.upper - margin + 1e-12)
        assert np.all((case.q_goal >= robot.lower) & (case.q_goal <= robot.upper))
        np.testing.assert_allclose(case.T_goal, robot.fk(case.q_goal), atol=1e-12)
        if case_set == "local":
            assert np.abs(case.q_goal - case.q_start).max() <= bench_cases.LOCAL_OFFSET


def test_stock_mink_loop_stays_inside_the_limits() -> None:
    robot = robots.get("baxter")
    case = bench_cases.make_cases(robot, "baxter", "global", 1)[0]
    path = stock_mink_path(robot, case.q_start, case.T_goal)
    assert path.q.shape == (1 + path.solves, robot.n)
    np.testing.assert_array_equal(path.q[0], case.q_start)
    m = evaluate_path(robot, path.q, robot.fk(case.q_start), case.T_goal)
    assert m.max_limit_violation == 0.0
    step = scoring.MAX_STEP * robot.velocity_limits / robot.velocity_limits.max()
    assert np.all(np.abs(np.diff(path.q, axis=0)) <= step + 1e-9)


def test_stock_mink_loop_runs_in_a_scene_and_leaves_its_other_joints_at_qpos0() -> None:
    arm = robots.get("baxter")
    scene = Robot.from_mjcf(scene_path("baxter_door.xml"), arm.ee_site, arm.names)
    assert scene.model.nq > scene.n  # the door hinge and the knob
    case = bench_cases.make_cases(arm, "baxter", "local", 1)[0]
    path = stock_mink_path(scene, case.q_start, scene.fk(case.q_goal), targets=10, settle=5)
    others = np.setdiff1d(np.arange(scene.model.nq), scene.qpos_adr)
    assert path.solves == 15 and not path.failed
    np.testing.assert_array_equal(path.qpos[scene.qpos_adr], path.q[-1])
    np.testing.assert_array_equal(path.qpos[others], scene.model.qpos0[others])


@pytest.mark.slow
def test_quick_run_writes_both_files_with_every_column(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(bench, "OSQP_CASES", 1)
    table = bench.run(out_dir=tmp_path, cases=2, quick=True)
    header = table.splitlines()[0]
    for column in plan_report.TABLE_COLUMNS:
        assert f" {column} " in header
    for arm in robots.BUNDLED:
        for case_set in bench_cases.SETS:
            for column in runners.COLUMNS:
                assert f"| {arm} | {case_set} | {column} |" in table
            assert f"| {arm} | {case_set} | {bench.SAME_CASES} | 1/1 " in table
            assert f"| {arm} | {case_set} | qp (osqp) | 1/1 " in table
    assert table in (tmp_path / "benchmark.md").read_text()
    record = json.loads((tmp_path / "benchmark.json").read_text())
    assert record["cases_per_arm_and_set"] == 2
    assert record["osqp_cases_per_arm_and_set"] == 1
    lines = len(robots.BUNDLED) * len(bench_cases.SETS) * (len(runners.COLUMNS) + 1)
    assert len(record["summary"]) == lines
    assert all(not f["success"] for f in record["failures"])
    assert {"numpy", "mujoco", "mink"} <= set(record["machine"]["versions"])
    assert record["command"] == f"sclerp-qp bench plan --out {tmp_path} --cases 2 --quick"
    for s in record["summary"]:
        if s["column"].startswith("qp"):
            assert s["outside_limits"] == 0 and s["false_claims"] == 0


def test_zero_cases_is_refused() -> None:
    with pytest.raises(InvalidInputError, match="cases must be >= 1"):
        bench.run(cases=0)


def test_forced_table_lists_a_branch_exit_and_keeps_it_out_of_the_rest() -> None:
    robot = robots.ur5e()
    cases = bench_cases.make_cases(robot, "ur5e", "global", 12)
    run = runners.planner("qp", "daqp")
    chosen, outcomes = (cases[11], cases[0]), []  # repaired with a branch exit; on the screw
    for case in chosen:
        outcomes.append(
            {"qp (daqp)": scoring.score(robot, case, run(robot, case.q_start, case.T_goal))}
        )
    assert outcomes[0]["qp (daqp)"].deviation_combined > 0.1
    text = "\n".join(plan_report.forced_lines(chosen, outcomes))
    assert "| ur5e | global | 11 | — | — | 0.66, shoulder_lift |" in text
    assert "| ur5e | global | 2 | 0 | 1 | 1 |" in text
    assert "| ur5e | global | 0 |" not in text  # case 0 stays on the screw
