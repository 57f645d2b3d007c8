"""The example scripts run and write what they promise (into a temporary folder)."""

from __future__ import annotations

import runpy
from pathlib import Path

import mujoco
import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.apps.output import read_csv

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def run_example(name: str, out: Path) -> dict:
    module = runpy.run_path(str(EXAMPLES / f"{name}.py"), run_name="example")
    return module["main"](str(out))


def test_door_opening_keeps_the_hand_on_the_handle(tmp_path, capsys):
    results = run_example("door_opening", tmp_path)
    assert [str(p.status) for p in results["qp"]] == ["reached"] * 3
    gaps = [float(ln.split()[-2]) for ln in capsys.readouterr().out.splitlines() if "handle" in ln]
    assert len(gaps) == 2 and max(gaps) <= 1.0  # mm
    for move in ("approach", "twist", "open"):
        assert read_csv(tmp_path / "qp" / f"{move}.csv").q.shape[1] == 7
    assert (tmp_path / "qp" / "path.png").is_file() and (tmp_path / "summary.json").is_file()


@pytest.mark.slow
def test_compare_pinv_qp_shows_the_limit_violation(tmp_path):
    results = run_example("compare_pinv_qp", tmp_path)
    assert max(p.max_limit_violation for p in results["pinv"]) > 1.0  # e1 far below -0.05
    assert max(p.max_limit_violation for p in results["qp"]) == 0.0
    assert (tmp_path / "comparison.png").is_file()


@pytest.mark.slow
def test_custom_robot_reaches_its_goals(tmp_path):
    results = run_example("custom_robot", tmp_path)
    arm = runpy.run_path(str(EXAMPLES / "custom_robot.py"), run_name="example")["ARM"]
    for plan in results["qp"]:
        assert str(plan.status) == "reached"
        q_last = read_csv(tmp_path / "qp" / "goal2.csv").q[-1]
    np.testing.assert_allclose(arm.fk(q_last)[:3, 3], results["qp"][1].T_goal[:3, 3], atol=1e-4)
    assert (tmp_path / "qp" / "joints.png").is_file()


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.py")), ids=lambda p: p.stem)
def test_examples_default_to_the_ignored_out_folder(path):
    main = runpy.run_path(str(path), run_name="example")["main"]
    assert main.__defaults__ == (f"out/examples/{path.stem}",)


@pytest.mark.slow
def test_mink_tasks_keeps_the_users_limits_on_every_row(tmp_path):
    module = runpy.run_path(str(EXAMPLES / "mink_tasks.py"), run_name="example")
    results = module["main"](str(tmp_path))
    robot = sq.robots.baxter()
    data = mujoco.MjData(robot.model)
    joint = robot.model.joint("e1").id
    for plan in results["limited"]:
        assert str(plan.status) == "reached"
        np.testing.assert_allclose(robot.fk(plan.q[-1])[:3, 3], plan.T_goal[:3, 3], atol=1e-4)
        assert np.abs(np.diff(plan.q[:, :2], axis=0)).max() <= module["SHOULDER_STEP"] + 1e-9
        for q in plan.q:
            data.qpos[:] = q
            mujoco.mj_kinematics(robot.model, data)
            assert data.xanchor[joint][2] <= module["SHELF"] + 1e-3  # linearised over a row
    free = results["free"]
    assert max(np.abs(np.diff(p.q[:, :2], axis=0)).max() for p in free) > module["SHOULDER_STEP"]
    assert (tmp_path / "mink_tasks.png").is_file()
