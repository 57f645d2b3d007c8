"""SO(3) helpers: the hat map, the cross product of stacked vectors, the rotation vector (the log
of SO(3)) and the rotation angle."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray


def hat(w: NDArray) -> NDArray:
    """The skew-symmetric matrix ``[w]`` with ``[w] x = w x x``."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def cross(a: NDArray, b: NDArray) -> NDArray:
    """``a × b`` along the last axis, for stacks of small vectors (``np.cross`` is slower)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def rotation_vector(R: NDArray) -> NDArray:
    """The rotation vector ``theta * u`` of a rotation matrix (log of SO(3)), exact near pi."""
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = 0.5 * math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    cos = min(1.0, max(-1.0, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)))
    theta = math.atan2(s, cos)
    if theta < 1e-9:
        return 0.5 * w
    if math.pi - theta > 1e-4:
        return (theta / (2.0 * s)) * w
    # Near pi the skew part vanishes: take the axis from the symmetric part, sign from w.
    B = 0.5 * (R + R.T) - cos * np.eye(3)
    k = int(np.argmax(np.diag(B)))
    u = B[k] / math.sqrt(max(B[k, k], 1e-300))
    u /= np.linalg.norm(u)
    if u @ w < 0.0:
        u = -u
    return theta * u


def rotation_angle(R: NDArray) -> NDArray:
    """The rotation angle of each rotation matrix in ``R`` (..., 3, 3), in [0, pi].

    ``atan2(|vee(R - R^T)| / 2, (tr R - 1) / 2)``: accurate near 0 and near pi, where ``acos``
    of the trace alone loses half the digits. Not checked (a planner's inner loop calls it).
    """
    tr = np.trace(R, axis1=-2, axis2=-1)
    skew = np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
        axis=-1,
    )
    return np.arctan2(0.5 * np.linalg.norm(skew, axis=-1), 0.5 * (tr - 1.0))


def pairwise_rotation_angles(R_a: NDArray, R_b: NDArray) -> NDArray:
    """The angle of ``R_a[i]^T R_b[j]`` for every pair, (N_a, N_b), in [0, pi].

    The formula of :func:`rotation_angle` without forming the N_a x N_b products: with ``a_k``
    and ``b_k`` the k-th rows of ``R_a[i]`` and ``R_b[j]``, ``tr(R_a^T R_b) = sum_k a_k . b_k``
    and ``vee(A - A^T) = sum_k b_k x a_k`` for ``A = R_a^T R_b``; both are linear in either
    matrix's entries, so each is a sum over k of products of two (N, 3) columns, one
    ``(N_a, 3) x (N_b, 3)`` contraction a term: component c of the cross product is
    ``sum_k (b_k[c+1] a_k[c+2] - b_k[c+2] a_k[c+1])`` (indices mod 3). ``einsum``, not BLAS:
    the result does not depend on BLAS's thread count, so a plan's figures are the same in any
    worker.

    Args:
        R_a: Rotation matrices (N_a, 3, 3).
        R_b: Rotation matrices (N_b, 3, 3).
    """
    a = np.asarray(R_a, dtype=float).reshape(-1, 3, 3)
    b = np.asarray(R_b, dtype=float).reshape(-1, 3, 3)
    tr = np.einsum("ik,jk->ij", a.reshape(-1, 9), b.reshape(-1, 9))
    sin2 = np.zeros_like(tr)  # |vee(A - A^T)|^2 = (2 sin angle)^2
    for c in range(3):
        c1, c2 = (c + 1) % 3, (c + 2) % 3
        s = np.einsum("jk,ik->ij", b[:, :, c1], a[:, :, c2])
        s -= np.einsum("jk,ik->ij", b[:, :, c2], a[:, :, c1])
        sin2 += s * s
    return np.arctan2(0.5 * np.sqrt(sin2), 0.5 * (tr - 1.0))


def rotation_vectors(R: NDArray) -> NDArray:
    """The rotation vectors of ``R`` (K, 3, 3), vectorised; exact near pi (such rows go through
    :func:`rotation_vector`)."""
    w = np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], 1)
    s = 0.5 * np.linalg.norm(w, axis=1)
    c = np.clip(0.5 * (np.trace(R, axis1=1, axis2=2) - 1.0), -1.0, 1.0)
    theta = np.arctan2(s, c)
    factor = np.where(theta < 1e-9, 0.5, theta / (2.0 * np.maximum(s, 1e-300)))
    out = factor[:, None] * w
    for k in np.flatnonzero(np.pi - theta <= 1e-4):
        out[k] = rotation_vector(R[k])
    return out


def left_jacobian_inverse(phi: NDArray) -> NDArray:
    """``J_l^-1(phi) = I - [phi]/2 + (1/θ² - (1 + cos θ)/(2 θ sin θ)) [phi]²``, (K, 3, 3)."""
    theta = np.linalg.norm(phi, axis=1)
    small = theta < 1e-4
    th = np.where(small, 1.0, theta)
    coef = np.where(
        small,
        1.0 / 12.0 + theta**2 / 720.0,
        1.0 / th**2 - (1.0 + np.cos(th)) / (2.0 * th * np.sin(np.minimum(th, np.pi - 1e-9))),
    )
    P = np.zeros((len(phi), 3, 3))
    P[:, 0, 1], P[:, 0, 2], P[:, 1, 2] = -phi[:, 2], phi[:, 1], -phi[:, 0]
    P[:, 1, 0], P[:, 2, 0], P[:, 2, 1] = phi[:, 2], -phi[:, 1], phi[:, 0]
    return np.eye(3) + -0.5 * P + coef[:, None, None] * (P @ P)
