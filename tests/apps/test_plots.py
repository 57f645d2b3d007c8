"""Tests of sclerp_qp.apps.plots: the link polyline against the screw table, figures that decode."""

from __future__ import annotations

import math

import matplotlib.image as mpimg
import numpy as np
import pytest
from test_output import joint_line

from sclerp_qp import robots
from sclerp_qp.apps import plots

MOVES = ("approach", "twist", "open")


@pytest.fixture(scope="module")
def arm():
    return robots.baxter()


@pytest.fixture(scope="module")
def plans(arm):
    """Three hand-built moves; the first drives e1 below its limit (-0.05) like the seed's pinv."""
    q1 = np.array([0.5, -0.6, 0.0, -0.4, 0.0, 0.5, 0.0])
    q2 = q1 + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.5])
    q3 = np.array([0.8, -0.5, 0.2, 1.0, 0.0, 0.6, 1.5])
    return [joint_line(arm, a, b, 20) for a, b in ((np.zeros(7), q1), (q1, q2), (q2, q3))]


def test_link_points_follow_the_screw_table_and_end_at_the_end_effector(arm):
    """At q = 0 the anchors are the seed's points q_i (docs/design.md); the last point is FK."""
    b, c = robots.BAXTER, math.cos(math.pi / 4)
    elbow, wrist = b.l2 + b.l3, b.l2 + b.l3 + b.l5
    table = [
        (0.0, 0.0, 0.0),
        (b.l2 * c, b.l2 * c, b.l1),
        (0.0, 0.0, b.l1),
        (elbow * c, elbow * c, b.l1 - b.l4),
        (elbow * c, elbow * c, b.l1 - b.l4),
        (wrist * c, wrist * c, b.wrist_height),
        (wrist * c, wrist * c, b.wrist_height),
    ]
    chain = plots.link_points(arm, np.zeros(7))
    assert chain.shape == (9, 3)
    np.testing.assert_allclose(chain[1:8], table, atol=1e-9)
    q = np.array([0.3, -0.2, 0.5, 1.0, -0.7, 0.4, 1.1])
    np.testing.assert_allclose(plots.link_points(arm, q)[-1], arm.fk(q)[:3, 3], atol=1e-12)
    # The links are rigid: consecutive anchor distances do not depend on q.
    lengths = np.linalg.norm(np.diff(chain, axis=0), axis=1)
    moved = np.linalg.norm(np.diff(plots.link_points(arm, q), axis=0), axis=1)
    np.testing.assert_allclose(moved, lengths, atol=1e-12)


def decode(path):
    image = mpimg.imread(path)
    assert image.ndim == 3 and image.shape[2] in (3, 4)
    assert image.shape[0] >= 300 and image.shape[1] >= 300
    assert image[..., :3].std() > 0.05  # not a blank canvas
    return image


def test_path_figure_has_equal_axes_and_decodes(arm, plans, tmp_path):
    fig = plots.path_figure(arm, plans, MOVES)
    ax = fig.axes[0]
    spans = [np.ptp(lim) for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
    np.testing.assert_allclose(spans, spans[0])
    assert ax.get_xlabel() == "x (m)" and ax.get_zlabel() == "z (m)"
    assert ax._focal_length == np.inf  # orthographic: one scale an axis, not shrinking with depth
    np.testing.assert_allclose(ax.get_box_aspect(), ax.get_box_aspect()[0])
    legend = ax.get_legend()
    texts = [t.get_text() for t in legend.get_texts()]
    assert [t.split()[0] for t in texts[: len(MOVES)]] == list(MOVES)
    styles = {t: h.get_linestyle() for t, h in zip(texts, legend.legend_handles, strict=True)}
    assert styles["arm, move start"] == "--" and styles["arm, move end"] == "-"
    # the arms drawn match the legend: per move one dashed chain at its first row, one solid
    dashed = [line for line in ax.get_lines() if line.get_linestyle() == "--"]
    assert len(dashed) == len(MOVES)
    for line, plan in zip(dashed, plans, strict=True):
        chain = np.column_stack(line.get_data_3d())
        np.testing.assert_allclose(chain, plots.link_points(arm, plan.q[0]), atol=1e-12)
    decode(plots.save(fig, tmp_path / "path.png"))


def test_joints_figure_marks_exactly_the_rows_outside_the_limits(arm, plans, tmp_path):
    fig = plots.joints_figure(arm, plans, MOVES)
    q = np.vstack([p.q for p in plans])
    for j, ax in enumerate(fig.axes[: arm.n]):
        marked = [line for line in ax.get_lines() if line.get_marker() == "x"]
        outside = np.flatnonzero((q[:, j] < arm.lower[j]) | (q[:, j] > arm.upper[j]))
        if outside.size:
            np.testing.assert_array_equal(marked[0].get_xdata(), outside)
        else:
            assert not marked
        assert ax.get_ylabel() == f"{arm.names[j]} (rad)"
    assert any(line.get_marker() == "x" for line in fig.axes[3].get_lines())  # e1
    decode(plots.save(fig, tmp_path / "joints.png"))


def test_comparison_figure_shows_both_methods(arm, plans, tmp_path):
    pinv = [joint_line(arm, p.q[0], p.q[-1] + 0.05, 15, "pinv") for p in plans]
    fig = plots.comparison_figure(arm, {"pinv": pinv, "qp": plans}, MOVES, "pinv against qp")
    limits_ax = fig.axes[1]
    excursion = {
        line.get_label(): np.asarray(line.get_ydata())
        for line in limits_ax.get_lines()
        if not line.get_label().startswith("_")
    }
    expected = {}
    for method, moves in (("pinv", pinv), ("qp", plans)):
        q = np.vstack([p.q for p in moves])
        outside = np.maximum(np.maximum(arm.lower - q, q - arm.upper), 0.0)
        first = int(np.flatnonzero(outside[:, 3] > 0.0)[0])  # e1 is the farthest out
        expected[f"{method}: e1 outside from step {first}"] = outside.max(axis=1)
    assert list(excursion) == list(expected)
    for label, values in expected.items():
        np.testing.assert_allclose(excursion[label], values)
    assert outside.max() > 0.3  # qp's plan: e1 goes to -0.4, limit -0.05
    row = int(np.argmax(outside.max(axis=1)))
    peaks = {a.get_color(): a for a in limits_ax.texts if a.get_text().startswith("e1 = ")}
    assert peaks["tab:blue"].get_text() == f"e1 = {q[row, 3]:.2f} (limit -0.05)"
    assert peaks["tab:blue"].xy[0] == row and set(peaks) == {"tab:red", "tab:blue"}
    # every move's start labelled in each step panel, once per method, in the method's colour
    for ax in fig.axes[1:3]:
        labels = [(a.get_text(), a.xy[0], a.get_color()) for a in ax.texts if a.get_text() in MOVES]
        for colour, moves in (("tab:red", pinv), ("tab:blue", plans)):
            starts = np.cumsum([0] + [m.rows for m in moves[:-1]]).tolist()
            assert [(n, x) for n, x, c in labels if c == colour] == list(
                zip(MOVES, starts, strict=True)
            )
        dotted = [line for line in ax.get_lines() if line.get_linestyle() == ":"]
        assert len(dotted) == 2 * (len(MOVES) - 1)
    # pinv's path is drawn first, wide and pale, so qp's on top leaves it visible
    path_lines = fig.axes[0].get_lines()
    assert [line.get_label() for line in path_lines[:2]] == ["pinv", "qp"]
    assert path_lines[0].get_linewidth() > 2 * path_lines[1].get_linewidth()
    assert path_lines[0].get_alpha() < 1.0
    decode(plots.save(fig, tmp_path / "comparison.png"))


def test_timed_acceleration_panels_are_areas_ticked_at_the_limits(arm, plans, tmp_path):
    from sclerp_qp.apps.timed import time_moves

    timed = time_moves(arm, plans)
    fig = plots.timed_figure(arm, timed, MOVES)
    accel = fig.axes[2::3]
    assert len(accel) == arm.n
    for j, ax in enumerate(accel):
        limit = timed[0].trajectory.acceleration_limits[j]
        np.testing.assert_allclose(ax.get_yticks(), [-limit, 0.0, limit])
        assert len(ax.collections) == 1 and not [
            line for line in ax.get_lines() if len(line.get_xdata()) > 2
        ]  # the area, no jagged line
    decode(plots.save(fig, tmp_path / "joints_timed.png"))
