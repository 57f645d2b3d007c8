"""Tests of sclerp_qp.render: offscreen frames of the door scene where OpenGL works.

MuJoCo picks its OpenGL backend when it is imported, so the in-process tests use whatever this
process got (skipped with the reason where it is none); the subprocess test sets MUJOCO_GL=egl.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from PIL import Image

from sclerp_qp.apps import render
from sclerp_qp.apps.door_scene import default_scene


@pytest.fixture(scope="module")
def scene():
    return default_scene()


@pytest.fixture(scope="module")
def gl(scene):
    """Skip unless this process can make an offscreen OpenGL context."""
    try:
        render.offscreen_renderer(scene.model, 64, 48).close()
    except render.RenderUnavailable as exc:
        pytest.skip(f"no OpenGL in this process: {exc}")


def test_subsample_keeps_the_first_and_last_rows():
    idx = render.subsample(177, 60)
    assert idx[0] == 0 and idx[-1] == 176 and len(idx) == 60 and np.all(np.diff(idx) > 0)
    np.testing.assert_array_equal(render.subsample(5, 60), np.arange(5))


def test_frames_show_the_door_move(gl, scene, tmp_path):
    """A closed and an opened door render differently; the files decode at the asked size."""
    closed = scene.qpos(np.zeros(7), 0.0, 0.0)
    opened = scene.qpos(np.zeros(7), 1.2, 0.0)
    frames = render.render_frames(scene.model, np.array([closed, opened]), width=320, height=240)
    assert [f.shape for f in frames] == [(240, 320, 3)] * 2
    assert frames[0].std() > 5.0
    assert np.abs(frames[0].astype(int) - frames[1].astype(int)).mean() > 1.0
    files = render.render_motion(
        scene.model, np.array([closed, opened, closed]), [0, 1], ["closed", "open"], tmp_path
    )
    assert [f.name for f in files] == ["frame_0_closed.png", "frame_1_open.png", "motion.gif"]
    assert Image.open(files[0]).size == (render.WIDTH, render.HEIGHT)
    gif = Image.open(files[2])
    assert gif.n_frames == 3 and gif.size == (render.GIF_WIDTH, render.GIF_HEIGHT)


@pytest.mark.slow
def test_unavailable_context_is_reported_not_raised_raw(scene):
    """Without OpenGL the error is RenderUnavailable naming the fix (run in a subprocess)."""
    code = textwrap.dedent(
        """
        import mujoco
        from sclerp_qp.apps import render
        model = mujoco.MjModel.from_xml_string("<mujoco/>")
        try:
            render.offscreen_renderer(model).close()
            print("available")
        except render.RenderUnavailable as exc:
            print("unavailable:", exc)
        """
    )
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    assert done.returncode == 0, done.stderr
    out = done.stdout.strip()
    assert out == "available" or ("unavailable:" in out and "MUJOCO_GL=egl" in out)


@pytest.mark.slow
def test_door_renders_with_egl_in_a_subprocess(tmp_path):
    """``sclerp-qp door --render`` under MUJOCO_GL=egl writes key frames and GIFs."""
    out = tmp_path / "door"
    env = {**os.environ, "MUJOCO_GL": "egl", "MPLBACKEND": "Agg"}
    argv = ["door", "--method", "qp", "--render", "--out", str(out)]
    done = subprocess.run(
        [sys.executable, "-m", "sclerp_qp.apps.cli", *argv],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    if "renders skipped" in done.stderr:
        pytest.skip(f"EGL offscreen rendering unavailable here: {done.stderr.strip()[-200:]}")
    names = ["frame_0_start", "frame_1_approach", "frame_2_twist", "frame_3_open"]
    for name in names:
        image = np.asarray(Image.open(out / "qp" / f"{name}.png"))
        assert image.shape == (render.HEIGHT, render.WIDTH, 3) and image.std() > 5.0
    # The GIF plays at the trajectory's real speed: 40 ms frames over the timed duration.
    gif = Image.open(out / "qp" / "motion.gif")
    frames = []
    for k in range(gif.n_frames):
        gif.seek(k)
        frames.append(gif.info["duration"])
    assert set(frames) == {1000 * render.GIF_FRAME_SECONDS}
    summary = json.loads((out / "summary.json").read_text())
    total = summary["timing"]["methods"]["qp"]["duration_s"]
    assert abs(sum(frames) / 1000 - total) <= 2 * render.GIF_FRAME_SECONDS


def test_view_without_a_display_says_why(scene, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(render.RenderUnavailable, match="needs a display"):
        render.view(scene.model, scene.qpos(np.zeros(7), 0.0, 0.0)[None])
