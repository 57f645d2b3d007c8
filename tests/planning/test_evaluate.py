"""Tests for sclerp_qp.planning.evaluate: deviation from the screw path and limit bookkeeping."""

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.geometry.so3 import rotation_angle
from sclerp_qp.planning.evaluate import (
    combined_deviations,
    combined_screw_deviation,
    limit_violations,
    screw_deviation,
)


def _pose(angle_z, p):
    c, s = np.cos(angle_z), np.sin(angle_z)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = p
    return T


T0 = _pose(0.0, [0.5, 0.0, 0.2])
T1 = _pose(1.2, [0.1, 0.6, 0.5])


def test_poses_on_the_screw_have_no_deviation():
    poses = sq.sclerp(T0, T1, np.random.default_rng(0).uniform(0, 1, 30))
    dp, dr = screw_deviation(poses, T0, T1)
    assert dp < 1e-7 and dr < 1e-7  # the nearest-point search resolves tau to ~1e-7


@pytest.mark.parametrize("offset", [1e-4, 3e-3, 0.05])
def test_an_offset_along_the_normal_is_the_deviation(offset):
    tau = 0.37
    motion = sq.ScrewMotion.between(T0, T1)
    eps = 1e-6
    tangent = (motion.at(tau + eps)[:3, 3] - motion.at(tau - eps)[:3, 3]) / (2 * eps)
    normal = np.cross(tangent, [0.0, 0.0, 1.0])
    normal /= np.linalg.norm(normal)
    T = motion.at(tau)
    T[:3, 3] += offset * normal
    dp, dr = screw_deviation(T[None], T0, T1)
    assert dp == pytest.approx(offset, rel=2e-3)
    assert dr < 1e-7


def test_orientation_deviation_is_the_nearest_angle():
    T = sq.sclerp(T0, T1, 0.5)
    R_extra = _pose(0.0, [0, 0, 0])
    R_extra[:3, :3] = [[1, 0, 0], [0, np.cos(0.1), -np.sin(0.1)], [0, np.sin(0.1), np.cos(0.1)]]
    T = T @ R_extra
    dp, dr = screw_deviation(T[None], T0, T1)
    assert dr == pytest.approx(0.1, abs=1e-6)
    assert dp < 1e-7


def test_rotation_angle_of_batches():
    R = np.stack([_pose(a, [0, 0, 0])[:3, :3] for a in (0.0, 0.5, np.pi - 1e-9)])
    np.testing.assert_allclose(rotation_angle(R), [0.0, 0.5, np.pi - 1e-9], atol=1e-9)


def test_limit_violations_name_first_and_worst_rows():
    q = np.array([[0.0, 0.0], [1.2, 0.0], [1.5, -0.1], [0.5, 0.0]])
    out = limit_violations(q, np.array([-1.0, -0.05]), np.array([1.0, 1.0]), ("a", "b"))
    assert [v.joint for v in out] == ["a", "b"]
    a, b = out
    assert (a.row, a.worst_row, a.value, a.bound) == (1, 2, 1.5, 1.0)
    assert a.amount == pytest.approx(0.5)
    assert (b.row, b.worst_row, b.bound) == (2, 2, -0.05)
    assert limit_violations(q[:1], np.array([-1.0, -1.0]), np.array([1.0, 1.0]), ("a", "b")) == ()


def _brute_combined(poses, weight, samples=20001):
    taus = np.linspace(0.0, 1.0, samples)
    path = sq.ScrewMotion.between(T0, T1).at(taus)
    worst = 0.0
    for T in poses:
        d = np.linalg.norm(path[:, :3, 3] - T[:3, 3], axis=1)
        d = d + weight * rotation_angle(np.swapaxes(path[:, :3, :3], 1, 2) @ T[:3, :3])
        worst = max(worst, float(d.min()))
    return worst


def test_combined_deviation_matches_a_dense_tau_grid():
    rng = np.random.default_rng(3)
    motion = sq.ScrewMotion.between(T0, T1)
    poses = motion.at(rng.uniform(0, 1, 12))
    for T in poses:  # off the screw in position and orientation, by different amounts
        axis = rng.normal(size=3)
        axis *= rng.uniform(0.01, 0.8) / np.linalg.norm(axis)
        T[:3, :3] = T[:3, :3] @ _rotvec(axis)
        T[:3, 3] += rng.normal(scale=0.05, size=3)
    brute = _brute_combined(poses, 0.1)
    got = combined_screw_deviation(poses, T0, T1, 0.1)
    assert got == pytest.approx(brute, abs=1e-6)
    # Jointly minimised, it bounds each separate measure from above.
    dp, dr = screw_deviation(poses, T0, T1)
    assert got >= dp - 1e-9 and got >= 0.1 * dr - 1e-9
    each = combined_deviations(poses, T0, T1, 0.1)
    assert each.shape == (12,) and each.max() == pytest.approx(got)


def test_combined_deviation_is_zero_on_the_screw_and_counts_orientation():
    poses = sq.sclerp(T0, T1, np.linspace(0, 1, 9))
    assert combined_screw_deviation(poses, T0, T1) < 1e-7
    T = sq.sclerp(T0, T1, 0.0) @ _pose(0.0, [0, 0, 0])
    T[:3, :3] = T[:3, :3] @ _rotvec(np.array([0.0, 0.0, -0.2]))  # turned back before the start
    assert combined_screw_deviation(T[None], T0, T1, 0.1) == pytest.approx(0.02, abs=1e-6)


def _rotvec(w):
    theta = np.linalg.norm(w)
    if theta == 0.0:
        return np.eye(3)
    k = w / theta
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * K @ K
