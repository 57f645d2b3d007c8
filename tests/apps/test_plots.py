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
    assert [t.get_text().split()[0] for t in ax.get_legend().get_texts()] == list(MOVES)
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
    assert list(excursion) == ["pinv", "qp"]
    q = np.vstack([p.q for p in plans])
    expected = np.maximum(np.maximum(arm.lower - q, q - arm.upper), 0.0).max(axis=1)
    np.testing.assert_allclose(excursion["qp"], expected)
    assert expected.max() > 0.3  # e1 goes to -0.4, limit -0.05
    decode(plots.save(fig, tmp_path / "comparison.png"))
