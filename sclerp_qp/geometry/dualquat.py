"""Quaternion and unit dual quaternion algebra (the seed's "Quat Math").

Conventions:

- A quaternion is a scalar-first array ``(w, x, y, z)`` of shape ``(..., 4)``; a rotation is a
  unit quaternion ``Q = (cos(θ/2), sin(θ/2)·u)``. ``Q`` and ``−Q`` are the same rotation.
- A unit dual quaternion ``A = Q + ε·D`` is an array ``[Q, D]`` of shape ``(..., 8)`` with
  ``D = ½·(0, p) ⊗ Q``, ``p`` the translation; hence ``Q·D = 0`` and ``p = vec(2·D ⊗ Q*)``.
  ``A`` and ``−A`` are the same pose. ``A_world_ee`` maps end-effector coordinates to world ones
  exactly as the 4x4 transform ``T_world_ee`` does, and ``A_ab ⊗ A_bc = A_ac``.
- A twist is ``ξ = (ω, v)`` in R⁶, angular part first (Lynch & Park). The logarithms return Lie
  algebra elements: ``quat_log(Q) = ω`` with ``Q = exp(½·(0, ω))`` and ``dq_log(A) = ξ`` with
  ``T = exp([ξ])``, i.e. twice the quaternion logarithm. They take the *shorter way*: the rotation
  angle ``|ω|`` lies in ``[0, π]``, so ``A`` and ``−A`` have the same logarithm.

Leading axes are batch axes wherever that is cheap. Every public function validates its input and
raises :class:`~sclerp_qp.errors.InvalidQuaternionError` (bad quaternions and dual quaternions) or
another :class:`~sclerp_qp.errors.InvalidInputError`; the underscore kernels do not validate and are
for the package's inner loops.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import as_array, as_transforms
from ..errors import InvalidInputError, InvalidQuaternionError

UNIT_TOLERANCE = 1e-6
"""Largest ``| |Q| − 1 |`` and ``|Q·D|`` accepted for a unit (dual) quaternion."""

PURE_TRANSLATION_ANGLE = 1e-9
"""Rotation angle (rad) below which :func:`screw_parameters` calls a motion a pure translation."""

_SERIES_ANGLE = 1e-2
_CONJ = np.array([1.0, -1.0, -1.0, -1.0])


class ScrewParameters(NamedTuple):
    """The screw of a rigid motion: turn by ``theta`` about the line ``(u, m)``, slide by ``d``.

    The line has unit direction ``u`` and moment ``m = q × u`` for any point ``q`` on it; its point
    nearest the origin is ``u × m``. The twist of the motion is ``ξ = (θ·u, θ·m + d·u)``.

    A pure translation (``theta < PURE_TRANSLATION_ANGLE``) has no finite axis. By convention
    ``theta = 0``, ``u`` is the direction of the translation, ``d`` its length and ``m = 0`` (the
    line through the origin). The identity has ``theta = d = 0`` and ``u = m = 0``.

    Attributes:
        theta: Rotation angle about the axis in ``[0, π]`` (rad), the shorter way round.
        d: Translation along the axis (m); the pitch is ``d / theta``.
        u: Unit direction of the screw axis, shape (3,).
        m: Moment of the screw axis (m), shape (3,).
    """

    theta: float
    d: float
    u: NDArray
    m: NDArray


# Kernels: no validation, any leading batch shape.


def _qmul(a: NDArray, b: NDArray) -> NDArray:
    if a.ndim == 1 and b.ndim == 1:  # Python floats are much faster than 0-d arrays
        (aw, ax, ay, az), (bw, bx, by, bz) = a.tolist(), b.tolist()
        out = np.empty(4)
    else:
        aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
        bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
        out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = aw * bw - ax * bx - ay * by - az * bz
    out[..., 1] = aw * bx + ax * bw + ay * bz - az * by
    out[..., 2] = aw * by - ax * bz + ay * bw + az * bx
    out[..., 3] = aw * bz + ax * by - ay * bx + az * bw
    return out


def _qconj(q: NDArray) -> NDArray:
    return q * _CONJ


def _quat_from_matrix(R: NDArray) -> NDArray:
    # Each row of the symmetric matrix K is 4·q_i·q; take the row with the largest diagonal entry
    # (|q_i| >= 1/2 there), which is well conditioned for every rotation (Shepperd's method).
    rows = R.tolist() if R.ndim == 2 else np.moveaxis(R, (-2, -1), (0, 1))
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rows
    K = np.array(
        [
            [1.0 + r00 + r11 + r22, r21 - r12, r02 - r20, r10 - r01],
            [r21 - r12, 1.0 + r00 - r11 - r22, r01 + r10, r02 + r20],
            [r02 - r20, r01 + r10, 1.0 - r00 + r11 - r22, r12 + r21],
            [r10 - r01, r02 + r20, r12 + r21, 1.0 - r00 - r11 + r22],
        ]
    )
    if R.ndim > 2:
        K = np.moveaxis(K, (0, 1), (-2, -1))
    i = np.argmax(np.diagonal(K, axis1=-2, axis2=-1), axis=-1)
    q = np.take_along_axis(K, i[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0.0, -q, q)


def _quat_to_matrix(q: NDArray) -> NDArray:
    # Homogeneous of degree 2 in q (w² + x² − y² − z² rather than 1 − 2(y² + z²)): the same for
    # a unit q, and a quadratic form, which ScrewMotion relies on.
    w, x, y, z = q.tolist() if q.ndim == 1 else (q[..., 0], q[..., 1], q[..., 2], q[..., 3])
    R = np.empty((*q.shape[:-1], 3, 3))
    R[..., 0, 0] = w * w + x * x - y * y - z * z
    R[..., 0, 1] = 2.0 * (x * y - w * z)
    R[..., 0, 2] = 2.0 * (x * z + w * y)
    R[..., 1, 0] = 2.0 * (x * y + w * z)
    R[..., 1, 1] = w * w - x * x + y * y - z * z
    R[..., 1, 2] = 2.0 * (y * z - w * x)
    R[..., 2, 0] = 2.0 * (x * z - w * y)
    R[..., 2, 1] = 2.0 * (y * z + w * x)
    R[..., 2, 2] = w * w - x * x - y * y + z * z
    return R


def _pure(v: NDArray) -> NDArray:
    return np.concatenate([np.zeros((*v.shape[:-1], 1)), v], axis=-1)


def _dq_mul(A: NDArray, B: NDArray) -> NDArray:
    Qa, Da = A[..., :4], A[..., 4:]
    Qb, Db = B[..., :4], B[..., 4:]
    return np.concatenate([_qmul(Qa, Qb), _qmul(Qa, Db) + _qmul(Da, Qb)], axis=-1)


def _dq_conj(A: NDArray) -> NDArray:
    return np.concatenate([_qconj(A[..., :4]), _qconj(A[..., 4:])], axis=-1)


def _dq_from_pose(p: NDArray, Q: NDArray) -> NDArray:
    return np.concatenate([Q, 0.5 * _qmul(_pure(p), Q)], axis=-1)


def _dq_to_pose(A: NDArray) -> tuple[NDArray, NDArray]:
    Q = A[..., :4]
    return 2.0 * _qmul(A[..., 4:], _qconj(Q))[..., 1:], Q


def _dq_from_transform(T: NDArray) -> NDArray:
    return _dq_from_pose(T[..., :3, 3], _quat_from_matrix(T[..., :3, :3]))


def _dq_to_transform(A: NDArray) -> NDArray:
    p, Q = _dq_to_pose(A)
    T = np.zeros((*A.shape[:-1], 4, 4))
    T[..., :3, :3] = _quat_to_matrix(Q)
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


def _dq_shorter(A: NDArray) -> NDArray:
    return np.where(A[..., :1] < 0.0, -A, A)


def _sinc(a: NDArray | float) -> NDArray | float:
    """sin(a) / a, for an array or (faster) a float."""
    if isinstance(a, float):
        return math.sin(a) / a if a > _SERIES_ANGLE else 1.0 - a * a / 6.0 + a**4 / 120.0
    return np.sinc(a / np.pi)


def _sinc_derivative_over_a(a: NDArray | float) -> NDArray | float:
    """(a·cos a − sin a) / a³, the derivative of sin(a)/a divided by a, for an array or a float."""
    if isinstance(a, float):
        if a > _SERIES_ANGLE:
            return (a * math.cos(a) - math.sin(a)) / a**3
        return -1.0 / 3.0 + a * a / 30.0 - a**4 / 840.0
    small = a < _SERIES_ANGLE
    a_safe = np.where(small, 1.0, a)
    a2 = a * a
    series = -1.0 / 3.0 + a2 / 30.0 - a2 * a2 / 840.0
    direct = (a_safe * np.cos(a_safe) - np.sin(a_safe)) / a_safe**3
    return np.where(small, series, direct)


def _dq_log(A: NDArray) -> NDArray:
    # With half angle a = θ/2, φ = ω/2 and ψ = v/2, the dual-number exponential is
    #   Q = (cos a, s·φ),  D = (−(φ·ψ)·s, s·ψ + (φ·ψ)·k·φ),
    #   s = sin(a)/a,  k = (a cos a − sin a)/a³.
    # On the shorter way a <= π/2, so s >= 2/π and the inversion below is well conditioned.
    A = _dq_shorter(A)
    Q, D = A[..., :4], A[..., 4:]
    a = np.arctan2(np.linalg.norm(Q[..., 1:], axis=-1), Q[..., 0])
    s = _sinc(a)[..., None]
    phi = Q[..., 1:] / s
    phi_psi = -D[..., :1] / s
    psi = (D[..., 1:] - phi_psi * _sinc_derivative_over_a(a)[..., None] * phi) / s
    return 2.0 * np.concatenate([phi, psi], axis=-1)


def _dq_exp(xi: NDArray) -> NDArray:
    phi, psi = 0.5 * xi[..., :3], 0.5 * xi[..., 3:]
    a = np.linalg.norm(phi, axis=-1)
    s = _sinc(a)[..., None]
    phi_psi = np.sum(phi * psi, axis=-1, keepdims=True)
    k = _sinc_derivative_over_a(a)[..., None]
    return np.concatenate(
        [np.cos(a)[..., None], s * phi, -phi_psi * s, s * psi + phi_psi * k * phi], axis=-1
    )


def _screw_parameters(xi: NDArray) -> ScrewParameters:
    omega, v = xi[:3], xi[3:]
    theta = min(float(np.linalg.norm(omega)), np.pi)
    if theta < PURE_TRANSLATION_ANGLE:
        d = float(np.linalg.norm(v))
        u = v / d if d > 0.0 else np.zeros(3)
        return ScrewParameters(0.0, d, u, np.zeros(3))
    u = omega / theta
    d = float(u @ v)
    return ScrewParameters(theta, d, u, (v - d * u) / theta)


# Validation.


def _as_quaternion(q: ArrayLike, name: str, unit: bool) -> NDArray:
    try:
        a = as_array(q, name)
    except InvalidInputError as exc:
        raise InvalidQuaternionError(str(exc)) from exc
    if a.ndim == 0 or a.shape[-1] != 4:
        raise InvalidQuaternionError(f"{name} must have shape (4,) or (k, 4), got {a.shape}")
    if unit:
        _check_unit(np.linalg.norm(a, axis=-1), name)
    return a


def _as_dual_quaternion(A: ArrayLike, name: str) -> NDArray:
    try:
        a = as_array(A, name)
    except InvalidInputError as exc:
        raise InvalidQuaternionError(str(exc)) from exc
    if a.ndim == 0 or a.shape[-1] != 8:
        raise InvalidQuaternionError(
            f"{name} must be a dual quaternion [Q, D] of shape (8,) or (k, 8), got {a.shape}"
        )
    _check_unit(np.linalg.norm(a[..., :4], axis=-1), f"{name} real part Q")
    dot = np.abs(np.sum(a[..., :4] * a[..., 4:], axis=-1)).max()
    if dot > UNIT_TOLERANCE:
        raise InvalidQuaternionError(
            f"{name} is not a unit dual quaternion: |Q·D| = {dot:.3g} must be 0; use dq_normalize"
        )
    return a


def _check_unit(norm: NDArray, name: str) -> None:
    if np.any(norm == 0.0):
        raise InvalidQuaternionError(f"{name} is the zero quaternion; a rotation needs |q| = 1")
    worst = norm.flat[np.argmax(np.abs(norm - 1.0))]
    if abs(worst - 1.0) > UNIT_TOLERANCE:
        raise InvalidQuaternionError(
            f"{name} must have unit norm (within {UNIT_TOLERANCE:g}), got |q| = {worst:.6g}"
        )


def _as_rotations(R: ArrayLike, name: str) -> NDArray:
    a = as_array(R, name)
    if a.ndim not in (2, 3) or a.shape[-2:] != (3, 3):
        raise InvalidInputError(f"{name} must have shape (3, 3) or (k, 3, 3), got {a.shape}")
    T = np.zeros((*a.shape[:-2], 4, 4))
    T[..., :3, :3] = a
    T[..., 3, 3] = 1.0
    return as_transforms(T, name)[..., :3, :3]


# Quaternions.


def quat_mul(a: ArrayLike, b: ArrayLike) -> NDArray:
    """The Hamilton product ``a ⊗ b`` of quaternions, shape (..., 4) (batches broadcast).

    For rotations, ``quat_to_matrix(a ⊗ b) = quat_to_matrix(a) @ quat_to_matrix(b)``.
    """
    return _qmul(_as_quaternion(a, "a", unit=False), _as_quaternion(b, "b", unit=False))


def quat_conj(q: ArrayLike) -> NDArray:
    """The conjugate ``q* = (w, −x, −y, −z)``; the inverse rotation for a unit quaternion."""
    return _qconj(_as_quaternion(q, "q", unit=False))


def quat_normalize(q: ArrayLike) -> NDArray:
    """``q / |q|`` for a nonzero quaternion ``q``, shape (..., 4).

    Raises:
        InvalidQuaternionError: If ``q`` is zero (or has NaN, inf, the wrong shape).
    """
    a = _as_quaternion(q, "q", unit=False)
    n = np.linalg.norm(a, axis=-1, keepdims=True)
    if np.any(n == 0.0):
        raise InvalidQuaternionError("q is the zero quaternion; it has no direction to normalise")
    return a / n


def quat_from_matrix(R: ArrayLike) -> NDArray:
    """The unit quaternion of a rotation matrix, with ``w >= 0``.

    Args:
        R: Rotation matrix (3, 3) or batch (k, 3, 3), orthonormal with det +1.

    Returns:
        ``Q`` of shape (4,) or (k, 4) with ``quat_to_matrix(Q) = R``.
    """
    return _quat_from_matrix(_as_rotations(R, "R"))


def quat_to_matrix(q: ArrayLike) -> NDArray:
    """The rotation matrix (..., 3, 3) of a unit quaternion ``q`` (..., 4)."""
    a = _as_quaternion(q, "q", unit=True)
    return _quat_to_matrix(a / np.linalg.norm(a, axis=-1, keepdims=True))


def quat_log(q: ArrayLike) -> NDArray:
    """The rotation vector ``ω = θ·u`` of a unit quaternion, the shorter way (``θ`` in [0, π]).

    ``q`` and ``−q`` give the same ``ω``; ``quat_exp(ω)`` returns whichever of them has ``w >= 0``.
    """
    a = _as_quaternion(q, "q", unit=True)
    a = np.where(a[..., :1] < 0.0, -a, a)
    half = np.arctan2(np.linalg.norm(a[..., 1:], axis=-1), a[..., 0])
    return a[..., 1:] / (0.5 * _sinc(half)[..., None])


def quat_exp(omega: ArrayLike) -> NDArray:
    """The unit quaternion ``(cos(θ/2), sin(θ/2)·u)`` of a rotation vector ``ω = θ·u`` (..., 3)."""
    w = as_array(omega, "omega")
    if w.ndim == 0 or w.shape[-1] != 3:
        raise InvalidInputError(f"omega must have shape (3,) or (k, 3), got {w.shape}")
    half = 0.5 * np.linalg.norm(w, axis=-1)
    return np.concatenate([np.cos(half)[..., None], 0.5 * _sinc(half)[..., None] * w], axis=-1)


# Unit dual quaternions.


def dq_mul(A: ArrayLike, B: ArrayLike) -> NDArray:
    """The product ``A ⊗ B = Q_a Q_b + ε (Q_a D_b + D_a Q_b)``; the pose of ``T_A @ T_B``."""
    return _dq_mul(_as_dual_quaternion(A, "A"), _as_dual_quaternion(B, "B"))


def dq_conj(A: ArrayLike) -> NDArray:
    """The conjugate ``A* = Q* + ε D*`` (quaternion conjugate of both parts), the inverse pose."""
    return _dq_conj(_as_dual_quaternion(A, "A"))


def dq_normalize(A: ArrayLike) -> NDArray:
    """The nearest unit dual quaternion: ``Q ← Q/|Q|``, ``D ← D/|Q|`` minus its part along ``Q``.

    Raises:
        InvalidQuaternionError: If the real part ``Q`` is zero (or NaN, inf, wrong shape).
    """
    try:
        a = as_array(A, "A")
    except InvalidInputError as exc:
        raise InvalidQuaternionError(str(exc)) from exc
    if a.ndim == 0 or a.shape[-1] != 8:
        raise InvalidQuaternionError(f"A must have shape (8,) or (k, 8), got {a.shape}")
    n = np.linalg.norm(a[..., :4], axis=-1, keepdims=True)
    if np.any(n == 0.0):
        raise InvalidQuaternionError("A has a zero real part Q; it is not a pose")
    Q, D = a[..., :4] / n, a[..., 4:] / n
    D = D - np.sum(Q * D, axis=-1, keepdims=True) * Q
    return np.concatenate([Q, D], axis=-1)


def dq_shorter(A: ArrayLike) -> NDArray:
    """``A`` or ``−A``, whichever has ``q0 >= 0``: the same pose, with rotation angle in [0, π]."""
    return _dq_shorter(_as_dual_quaternion(A, "A"))


def dq_from_pose(p: ArrayLike, Q: ArrayLike) -> NDArray:
    """The unit dual quaternion ``Q + ε ½ (0, p) ⊗ Q`` of translation ``p`` (..., 3) and ``Q``."""
    pa = as_array(p, "p")
    if pa.ndim == 0 or pa.shape[-1] != 3:
        raise InvalidInputError(f"p must have shape (3,) or (k, 3), got {pa.shape}")
    Qa = _as_quaternion(Q, "Q", unit=True)
    if pa.shape[:-1] != Qa.shape[:-1]:
        raise InvalidInputError(f"p {pa.shape} and Q {Qa.shape} must have the same batch shape")
    return _dq_from_pose(pa, Qa / np.linalg.norm(Qa, axis=-1, keepdims=True))


def dq_to_pose(A: ArrayLike) -> tuple[NDArray, NDArray]:
    """The translation ``p = vec(2 D ⊗ Q*)`` (..., 3) and rotation ``Q`` (..., 4) of ``A``."""
    return _dq_to_pose(_as_dual_quaternion(A, "A"))


def dq_from_transform(T: ArrayLike) -> NDArray:
    """The unit dual quaternion (8,) or (k, 8) of a rigid transform (4, 4) or (k, 4, 4).

    The rotation part has ``q0 >= 0``.
    """
    return _dq_from_transform(as_transforms(T, "T"))


def dq_to_transform(A: ArrayLike) -> NDArray:
    """The rigid transform (..., 4, 4) of a unit dual quaternion (..., 8); ``±A`` give the same."""
    return _dq_to_transform(_as_dual_quaternion(A, "A"))


def dq_log(A: ArrayLike) -> NDArray:
    """The twist ``ξ = (ω, v)`` (..., 6) with ``T = exp([ξ])``, the shorter way (``|ω| <= π``).

    As a dual quaternion, ``log A = ½ (0, ω) + ε ½ (0, v)``. For the screw of
    :func:`screw_parameters`, ``ω = θ·u`` and ``v = θ·m + d·u``. ``A`` and ``−A`` give the same
    twist, which equals mink's ``SE3.log`` with its halves swapped (mink orders ``(v, ω)``).
    """
    return _dq_log(_as_dual_quaternion(A, "A"))


def dq_exp(xi: ArrayLike) -> NDArray:
    """The unit dual quaternion ``exp(½(0, ω) + ε ½(0, v))`` of a twist ``ξ = (ω, v)`` (..., 6)."""
    x = as_array(xi, "xi")
    if x.ndim == 0 or x.shape[-1] != 6:
        raise InvalidInputError(f"xi must be a twist (ω, v) of shape (6,) or (k, 6), got {x.shape}")
    return _dq_exp(x)


def dq_pow(A: ArrayLike, tau: ArrayLike) -> NDArray:
    """The power ``A^τ = exp(τ log A)``: the fraction ``τ`` of the screw motion of ``A``.

    The screw is taken the shorter way, so ``A^1`` is ``A`` when ``q0 >= 0`` and ``−A`` (the same
    pose) otherwise, and ``A^τ ⊗ A^(1−τ) = A^1``. Any real ``τ`` is accepted.

    Args:
        A: Unit dual quaternion (8,) or batch (k, 8).
        tau: Exponent, a scalar or an array broadcasting against ``A``'s batch shape.

    Returns:
        Shape ``broadcast(A.shape[:-1], tau.shape) + (8,)``.
    """
    a = _as_dual_quaternion(A, "A")
    t = as_array(tau, "tau")
    return _dq_exp(t[..., None] * _dq_log(a))


def screw_parameters(A: ArrayLike) -> ScrewParameters:
    """The screw (theta, d, u, m) of the motion ``A`` (8,), the shorter way (theta in [0, π]).

    The axis ``(u, m)`` is expressed in the frame ``A`` is written in: for the relative motion
    ``A_start* ⊗ A_goal`` that is the start frame. See :class:`ScrewParameters` for the
    pure-translation convention.
    """
    a = _as_dual_quaternion(A, "A")
    if a.shape != (8,):
        raise InvalidQuaternionError(f"A must have shape (8,), got {a.shape}")
    return _screw_parameters(_dq_log(a))
