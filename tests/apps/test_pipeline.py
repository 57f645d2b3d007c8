"""Tests of sclerp_qp.apps.pipeline: plan every method, time, write, render, summarise."""

from __future__ import annotations

import json
import re
from contextlib import contextmanager

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.apps.folder import prepare_out_dir
from sclerp_qp.apps.output import read_csv, read_timed_csv
from sclerp_qp.apps.pipeline import RenderStep, TimingOptions, plan_methods, write_outputs
from sclerp_qp.apps.render import RenderUnavailable

pytestmark = pytest.mark.usefixtures("quick_figures")

Q_START = np.array([0.0, 0.0, 0.1, 0.0])
MOVES = ("goal1", "goal2")


@pytest.fixture(scope="module")
def planned():
    """Two SCARA moves with both methods, the stages the planning showed."""
    arm = sq.robots.scara()
    goals = [arm.fk(np.array([0.3, 0.3, 0.15, 0.2])), arm.fk(np.array([0.5, 0.2, 0.12, 0.0]))]
    shown, progress = [], []

    @contextmanager
    def stage(message, bar=False):
        shown.append((message, bar))
        yield progress.append if bar else None

    results = plan_methods(arm, Q_START, goals, ("qp", "pinv"), lambda m: f"plan {m}", stage)
    return arm, goals, results, (shown, progress)


def test_every_method_plans_the_moves_in_turn_with_the_stages_progress(planned):
    arm, goals, results, (shown, progress) = planned
    assert list(results) == ["qp", "pinv"]
    assert shown == [("plan qp", True), ("plan pinv", True)]
    assert progress and all(isinstance(p, sq.Progress) for p in progress)  # fed the stage's bar
    for plans in results.values():
        assert len(plans) == 2 and np.array_equal(plans[1].q[0], plans[0].q[-1])
        assert np.array_equal(plans[0].q[0], Q_START)
    for plan, T in zip(results["qp"], goals, strict=True):
        assert np.linalg.norm(arm.fk(plan.q[-1])[:3, 3] - T[:3, 3]) <= 1e-4


def test_the_outputs_are_written_summary_last_with_the_given_entries(planned, tmp_path):
    arm, _, results, _ = planned
    out = prepare_out_dir(tmp_path / "out")
    timing = TimingOptions(dt=0.02, velocity_scale=0.5, through=True)
    qp = {"qp": results["qp"]}
    written = write_outputs(
        out, arm, MOVES, qp, timing, title="t", summary={"robot": "scara", "b": 1}
    )
    assert written.files[-1] == out / "summary.json" and written.render_note == ""
    summary = json.loads((out / "summary.json").read_text())
    keys = list(summary)
    assert keys[keys.index("robot") :][:4] == ["robot", "b", "timing", "render_note"]
    assert summary["timing"]["through_moves"] is True and summary["timing"]["dt_s"] == 0.02
    assert sorted(summary["files"]) == sorted(
        p.relative_to(out).as_posix() for p in written.files[:-1]
    )
    for s in written.summaries:
        rows = read_csv(out / s.csv).q
        _, t, q, _, _ = read_timed_csv(out / s.timed_csv)
        np.testing.assert_allclose(q[[0, -1]], rows[[0, -1]], atol=2e-3)
        assert t[0] == pytest.approx(s.t_start) and t[-1] - t[0] == pytest.approx(s.duration)
    assert (out / "qp" / "path.png").is_file() and (out / "qp" / "joints_timed.png").is_file()


def test_a_render_step_adds_its_files_or_a_note(planned, tmp_path):
    arm, _, results, _ = planned
    qp = {"qp": results["qp"][:1]}

    def draw(results, timed, out):
        assert list(timed) == ["qp"] and len(timed["qp"]) == 1
        path = out / "qp" / "motion.gif"
        path.write_bytes(b"GIF89a")
        return [path]

    def unavailable(results, timed, out):
        raise RenderUnavailable("no OpenGL here")

    out = prepare_out_dir(tmp_path / "drawn")
    render = RenderStep("r", draw)
    written = write_outputs(out, arm, MOVES[:1], qp, TimingOptions(), render=render)
    assert out / "qp" / "motion.gif" in written.files
    assert "qp/motion.gif" in json.loads((out / "summary.json").read_text())["files"]
    out = prepare_out_dir(tmp_path / "skipped")
    render = RenderStep("r", unavailable)
    written = write_outputs(out, arm, MOVES[:1], qp, TimingOptions(), render=render)
    assert written.render_note == "renders skipped: no OpenGL here"
    assert json.loads((out / "summary.json").read_text())["render_note"] == written.render_note


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("dt", 0.0, "dt (--dt) must be a positive number of seconds"),
        ("velocity_scale", 1.5, "velocity_scale (--velocity-scale) must be in [1e-06, 1]"),
        ("acceleration_scale", float("nan"), "acceleration_scale (--acceleration-scale)"),
    ],
)
def test_timing_options_are_checked_when_made(field, value, message):
    with pytest.raises(sq.SclerpQPError, match=re.escape(message)):
        TimingOptions(**{field: value})
