"""Tests of geometry.so3: batched rotation vectors, pairwise angles, the left Jacobian's inverse."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import mink
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sclerp_qp
from sclerp_qp.geometry.so3 import (
    hat,
    left_jacobian_inverse,
    pairwise_rotation_angles,
    rotation_angle,
    rotation_vector,
    rotation_vectors,
)


def _rotations(rng, count):
    axes = rng.normal(size=(count, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([rng.uniform(0.0, np.pi, count - 3), [1e-12, np.pi - 1e-7, np.pi]])
    return angles[:, None] * axes


def test_rotation_vectors_equal_the_one_at_a_time_log_and_mink():
    phis = _rotations(np.random.default_rng(0), 200)
    R = np.array([mink.SO3.exp(phi).as_matrix() for phi in phis])
    batched = rotation_vectors(R)
    for k, phi in enumerate(phis):
        np.testing.assert_allclose(batched[k], rotation_vector(R[k]), atol=1e-9)
        if np.linalg.norm(phi) < np.pi - 1e-6:  # at pi, phi and -phi are the same rotation
            np.testing.assert_allclose(batched[k], phi, atol=1e-8)
    np.testing.assert_allclose(rotation_angle(R), np.linalg.norm(batched, axis=1), atol=1e-8)


def test_pairwise_rotation_angles_equal_the_angle_of_each_product():
    rng = np.random.default_rng(2)
    A = np.array([mink.SO3.exp(phi).as_matrix() for phi in _rotations(rng, 30)])
    B = np.array([mink.SO3.exp(phi).as_matrix() for phi in _rotations(rng, 20)])
    B[0], B[1] = A[4], A[5] @ mink.SO3.exp(np.array([np.pi - 1e-9, 0.0, 0.0])).as_matrix()
    got = pairwise_rotation_angles(A, B)
    assert got.shape == (30, 20)
    expected = rotation_angle(np.swapaxes(A[:, None], 2, 3) @ B[None])
    np.testing.assert_allclose(got, expected, atol=1e-12)
    assert got[4, 0] < 1e-12  # the same rotation, exactly, near 0 and near pi
    assert abs(got[5, 1] - (np.pi - 1e-9)) < 1e-12


_ANGLES_IN_A_PROCESS = """
import hashlib, mink, numpy as np
from sclerp_qp.geometry.screw import ScrewMotion
from sclerp_qp.geometry.so3 import pairwise_rotation_angles
rng = np.random.default_rng(3)
R = np.array([mink.SO3.exp(phi).as_matrix() for phi in rng.normal(size=(1301, 3))])
T_goal = mink.SE3.exp(np.array([0.3, -1.2, 0.8, 0.2, 0.1, -0.4])).as_matrix()
motion = ScrewMotion.between(np.eye(4), T_goal)
for value in (pairwise_rotation_angles(R[:300], R[300:]), motion.at(np.linspace(0, 1, 20001))):
    print(hashlib.sha256(value.tobytes()).hexdigest())
"""


def _digests_with_blas_threads(threads: int) -> str:
    env = {**os.environ, "OMP_NUM_THREADS": str(threads), "OPENBLAS_NUM_THREADS": str(threads)}
    env["PYTHONPATH"] = os.pathsep.join([str(Path(sclerp_qp.__file__).parents[1]), *sys.path])
    run = subprocess.run(
        [sys.executable, "-c", _ANGLES_IN_A_PROCESS], env=env, capture_output=True, text=True
    )
    assert run.returncode == 0, run.stderr
    return run.stdout


@pytest.mark.slow
def test_reported_angles_do_not_depend_on_the_blas_thread_count():
    # Ray's actors run with one BLAS thread. pairwise_rotation_angles by BLAS matrix products
    # gave other last digits with one thread than with two (300 x 1001 pairs), so a plan's
    # reported deviation differed between Ray and a serial run.
    assert _digests_with_blas_threads(1) == _digests_with_blas_threads(2)


def test_left_jacobian_inverse_inverts_the_left_jacobian():
    phis = _rotations(np.random.default_rng(1), 50)[:-2]  # J_l is singular at 2 pi only
    inverse = left_jacobian_inverse(phis)
    for phi, J_inv in zip(phis, inverse, strict=True):
        theta = np.linalg.norm(phi)
        P = hat(phi)
        if theta < 1e-8:
            J = np.eye(3) + 0.5 * P
        else:
            J = (
                np.eye(3)
                + (1 - np.cos(theta)) / theta**2 * P
                + (theta - np.sin(theta)) / theta**3 * P @ P
            )
        np.testing.assert_allclose(J_inv @ J, np.eye(3), atol=1e-8)


def _rodrigues(w):
    theta = np.linalg.norm(w)
    if theta == 0.0:
        return np.eye(3)
    K = hat(w / theta)
    return np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * K @ K


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-1, 1), min_size=3, max_size=3),
    st.floats(0.0, np.pi),
)
def test_rotation_vector_inverts_rodrigues(axis, angle):
    u = np.array(axis)
    if np.linalg.norm(u) < 1e-3:
        return
    w = angle * u / np.linalg.norm(u)
    got = rotation_vector(_rodrigues(w))
    np.testing.assert_allclose(_rodrigues(got), _rodrigues(w), atol=1e-9)
    assert abs(np.linalg.norm(got) - angle) < 1e-7


@pytest.mark.parametrize("angle", [np.pi, np.pi - 1e-7, np.pi - 1e-5])
def test_rotation_vector_near_pi(angle):
    u = np.array([0.3, -0.5, 0.81])
    u /= np.linalg.norm(u)
    got = rotation_vector(_rodrigues(angle * u))
    np.testing.assert_allclose(_rodrigues(got), _rodrigues(angle * u), atol=1e-9)
