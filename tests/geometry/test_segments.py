"""Segment-segment and segment-box distances against dense sampling, and their closest points."""

from __future__ import annotations

import numpy as np

from sclerp_qp.geometry.segments import (
    closest_segment_box_points,
    closest_segment_points,
    point_box_distances,
    segment_box_distances,
    segment_distances,
)

S = np.linspace(0.0, 1.0, 201)


def _points(p0, p1):
    return p0[:, None] + S[None, :, None] * (p1 - p0)[:, None]


def test_segment_distance_is_the_sampled_minimum_and_its_points_attain_it():
    rng = np.random.default_rng(0)
    p0, p1, q0, q1 = (rng.normal(size=(100, 3)) for _ in range(4))
    d, s, t = closest_segment_points(p0, p1, q0, q1)
    P, Q = _points(p0, p1), _points(q0, q1)
    sampled = np.linalg.norm(P[:, :, None] - Q[:, None, :], axis=-1).min(axis=(1, 2))
    assert np.all(d <= sampled + 1e-12)  # never above what sampling finds
    assert np.all(sampled - d < 2e-2)  # and within the sampling's resolution
    gap = (p0 + s[:, None] * (p1 - p0)) - (q0 + t[:, None] * (q1 - q0))
    assert np.allclose(np.linalg.norm(gap, axis=1), d, atol=1e-12)
    assert np.all((s >= 0) & (s <= 1) & (t >= 0) & (t <= 1))


def test_points_and_parallel_segments():
    a = np.array([[0.0, 0.0, 0.0]])
    b = np.array([[1.0, 0.0, 0.0]])
    up = np.array([0.5, 2.0, 0.0])
    right = np.array([3.0, 0.0, 0.0])
    side = np.array([0.2, 0.5, 0.0])
    # a point (length 0) against a segment, both ways, and two parallel segments 0.5 apart
    assert np.isclose(segment_distances(b, b, a + up, b + up)[0], 2.0)
    assert np.isclose(segment_distances(a, b, a + right, a + right)[0], 2.0)
    assert np.isclose(segment_distances(a, b, a + side, b + side)[0], 0.5)


def test_segment_box_distance_is_the_sampled_minimum():
    rng = np.random.default_rng(1)
    p0, p1 = rng.normal(size=(300, 3)), rng.normal(size=(300, 3))
    half = rng.uniform(0.05, 0.6, (300, 3))
    d, s = closest_segment_box_points(p0, p1, half)
    sampled = point_box_distances(_points(p0, p1), half[:, None]).min(axis=1)
    assert np.all(d <= sampled + 1e-12)
    assert np.all(sampled - d < 2e-2)
    at = p0 + s[:, None] * (p1 - p0)
    assert np.allclose(point_box_distances(at, half), d, atol=1e-12)
    assert np.allclose(segment_box_distances(p0, p1, half), d)


def test_a_segment_through_a_box_is_at_distance_zero():
    d = segment_box_distances(np.array([[-2.0, 0.1, 0.0]]), np.array([[2.0, 0.1, 0.0]]), np.ones(3))
    assert d[0] == 0.0
