"""Tests of geometry.so3: the batched rotation vector and the left Jacobian's inverse."""

from __future__ import annotations

import mink
import numpy as np

from sclerp_qp.geometry.so3 import (
    hat,
    left_jacobian_inverse,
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
