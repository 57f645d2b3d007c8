"""Tests for sclerp_qp.dualquat: round trips, group laws, logarithms against mink, bad input."""

import mink
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from mink.lie.utils import get_epsilon

from sclerp_qp.errors import InvalidInputError, InvalidQuaternionError, InvalidTransformError
from sclerp_qp.geometry.dualquat import (
    PURE_TRANSLATION_ANGLE,
    dq_conj,
    dq_exp,
    dq_from_pose,
    dq_from_transform,
    dq_log,
    dq_mul,
    dq_normalize,
    dq_pow,
    dq_shorter,
    dq_to_pose,
    dq_to_transform,
    quat_conj,
    quat_exp,
    quat_from_matrix,
    quat_log,
    quat_mul,
    quat_normalize,
    quat_to_matrix,
    screw_parameters,
)

IDENTITY = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])
_unit = st.floats(-1.0, 1.0, allow_nan=False)
_quats = st.tuples(_unit, _unit, _unit, _unit).filter(lambda q: np.linalg.norm(q) > 0.1)
_points = st.tuples(*[st.floats(-2.0, 2.0, allow_nan=False)] * 3)
FAST = settings(max_examples=60, deadline=None)
ROUNDING = 32 * np.finfo(float).eps
"""A few dozen roundings, relative to the size of the quantities compared (the worst seen over
tens of thousands of adversarial draws is about 6 eps)."""
UNDERFLOW = 32 * np.finfo(float).smallest_subnormal
"""The same for numbers so small that the spacing of subnormal floats is their resolution."""
MINK_EPSILON = get_epsilon(np.dtype(np.float64))
"""Below ``|q_xyz| < MINK_EPSILON`` mink's ``SO3.log`` returns ``ω = 0``."""


def _unit_quat(q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q)


def _transform(q, p) -> np.ndarray:
    return mink.SE3(np.concatenate([_unit_quat(q), p])).as_matrix()


def _rotation(axis, angle) -> np.ndarray:
    return mink.SO3.exp(angle * _unit_quat(np.r_[0.0, axis])[1:]).as_matrix()


@FAST
@given(_quats, _points)
def test_transform_round_trip_and_sign(q, p):
    T = _transform(q, p)
    A = dq_from_transform(T)
    assert np.abs(dq_to_transform(A) - T).max() < 1e-12
    assert np.abs(dq_to_transform(-A) - T).max() < 1e-12
    assert A[0] >= 0.0


@FAST
@given(_quats, _points)
def test_pose_round_trip(q, p):
    Q = _unit_quat(q)
    p_back, Q_back = dq_to_pose(dq_from_pose(p, Q))
    assert np.abs(p_back - p).max() < 1e-12
    assert np.abs(Q_back - Q).max() < 1e-12


@FAST
@given(_quats)
def test_quaternion_matrix_agrees_with_mink(q):
    Q = _unit_quat(q)
    R = mink.SO3(Q).as_matrix()
    assert np.abs(quat_to_matrix(Q) - R).max() < 1e-12
    Q_back = quat_from_matrix(R)
    assert Q_back[0] >= 0.0
    assert min(np.abs(Q_back - Q).max(), np.abs(Q_back + Q).max()) < 1e-12


def test_quat_from_matrix_near_pi_and_batch():
    Rs = np.stack([_rotation(axis, np.pi - 1e-7) for axis in np.eye(3)] + [np.eye(3)])
    Qs = quat_from_matrix(Rs)
    assert Qs.shape == (4, 4)
    assert np.abs(quat_to_matrix(Qs) - Rs).max() < 1e-12
    for R, Q in zip(Rs, Qs, strict=True):
        assert np.array_equal(quat_from_matrix(R), Q)


@FAST
@given(_quats, _quats)
def test_quaternion_product_composes_rotations(a, b):
    qa, qb = _unit_quat(a), _unit_quat(b)
    Rab = quat_to_matrix(quat_mul(qa, qb))
    assert np.abs(Rab - quat_to_matrix(qa) @ quat_to_matrix(qb)).max() < 1e-12
    assert np.abs(quat_mul(qa, quat_conj(qa)) - [1, 0, 0, 0]).max() < 1e-15


@FAST
@given(_quats, _points, _quats, _points)
def test_dual_quaternion_product_composes_transforms(qa, pa, qb, pb):
    Ta, Tb = _transform(qa, pa), _transform(qb, pb)
    A, B = dq_from_transform(Ta), dq_from_transform(Tb)
    assert np.abs(dq_to_transform(dq_mul(A, B)) - Ta @ Tb).max() < 1e-12
    assert np.abs(dq_to_transform(dq_conj(A)) - np.linalg.inv(Ta)).max() < 1e-12


def test_batches_match_single_calls():
    Ts = np.stack(
        [_transform(q, p) for q, p in [((1, 2, 3, 4), (1, 0, 0)), ((0, 1, 0, 0), (0, 2, 3))]]
    )
    As = dq_from_transform(Ts)
    assert As.shape == (2, 8)
    for T, A in zip(Ts, As, strict=True):
        assert np.array_equal(dq_from_transform(T), A)
    assert np.abs(dq_to_transform(As) - Ts).max() < 1e-12
    assert dq_mul(As, As[0]).shape == (2, 8)


def _mink_log_error(Q: np.ndarray, p) -> float:
    """How far mink's logarithms of the pose ``(Q, p)`` may be from the exact ones.

    mink's ``SO3.log`` returns ``ω = 0`` when ``|Q_xyz| < MINK_EPSILON``: off by the whole angle
    ``|ω| = 2·atan2(|Q_xyz|, |w|)``, and its ``SE3.log`` then takes ``v = p`` for
    ``V(ω)⁻¹ p = p − ½ ω × p + O(|ω|²)``, off by at most ``|ω|·|p|``. Elsewhere it is exact up
    to rounding.
    """
    sin_half = np.linalg.norm(Q[1:])
    if sin_half >= MINK_EPSILON:
        return 0.0
    return 2.0 * np.arctan2(sin_half, abs(Q[0])) * (1.0 + np.linalg.norm(p))


@FAST
@given(_quats, _points)
def test_logarithms_agree_with_mink(q, p):
    assume(abs(_unit_quat(q)[0]) > 1e-9)  # at exactly π both directions are right (mink gives 0)
    g = mink.SE3(np.concatenate([_unit_quat(q), p]))
    A = dq_from_transform(g.as_matrix())
    xi = dq_log(A)
    tolerance = ROUNDING * (1.0 + np.linalg.norm(p)) + _mink_log_error(g.wxyz_xyz[:4], p)
    assert np.abs(xi - np.concatenate([g.log()[3:], g.log()[:3]])).max() <= tolerance
    assert np.array_equal(dq_log(-A), xi)
    assert np.abs(dq_exp(xi) - dq_shorter(A)).max() <= tolerance
    omega = quat_log(g.wxyz_xyz[:4])
    assert np.abs(omega - g.rotation().log()).max() <= tolerance
    assert np.abs(quat_exp(omega) - A[:4]).max() <= ROUNDING


@FAST
@given(_quats, _points, st.floats(0.0, 1.0))
def test_power_splits_the_motion(q, p, tau):
    A = dq_from_transform(_transform(q, p))
    assert np.abs(dq_mul(dq_pow(A, tau), dq_pow(A, 1.0 - tau)) - A).max() < 1e-12
    assert np.abs(dq_pow(A, 1.0) - A).max() < 1e-12
    assert np.abs(dq_pow(A, 0.0) - IDENTITY).max() < 1e-15


@pytest.mark.parametrize("tau", [0.0, 0.3, 1.0, 2.5, -1.0])
def test_identity_power_is_identity(tau):
    assert np.array_equal(dq_pow(IDENTITY, tau), IDENTITY)
    assert np.array_equal(dq_pow(-IDENTITY, tau), IDENTITY)


def test_power_of_array_tau_and_near_pi():
    T = np.eye(4)
    T[:3, :3] = _rotation((0, 0, 1), np.pi - 1e-6)
    T[:3, 3] = [1.0, 2.0, 0.0]
    A = dq_from_transform(T)
    taus = np.linspace(0.0, 1.0, 5)
    powers = dq_pow(A, taus)
    assert powers.shape == (5, 8)
    for tau, P in zip(taus, powers, strict=True):
        assert np.abs(P - dq_pow(A, tau)).max() < 1e-15
    assert np.abs(powers[-1] - A).max() < 1e-12


def test_screw_parameters_of_a_rotation_about_an_offset_axis():
    # Rotate by 1 rad about the z axis through q = (1, 0, 0) while sliding 0.5 m along it.
    R = _rotation((0, 0, 1), 1.0)
    q = np.array([1.0, 0.0, 0.0])
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = q - R @ q + [0.0, 0.0, 0.5]
    s = screw_parameters(dq_from_transform(T))
    assert s.theta == pytest.approx(1.0, abs=1e-12)
    assert s.d == pytest.approx(0.5, abs=1e-12)
    assert np.abs(s.u - [0, 0, 1]).max() < 1e-12
    assert np.abs(s.m - np.cross(q, s.u)).max() < 1e-12


def test_screw_parameters_of_a_translation_and_the_identity():
    s = screw_parameters(dq_from_pose([0.0, 3.0, 4.0], [1, 0, 0, 0]))
    assert (s.theta, s.d) == (0.0, pytest.approx(5.0))
    assert np.allclose(s.u, [0.0, 0.6, 0.8]) and not s.m.any()
    s = screw_parameters(IDENTITY)
    assert (s.theta, s.d) == (0.0, 0.0) and not s.u.any() and not s.m.any()


@FAST
@given(_quats, _points)
def test_screw_parameters_rebuild_the_twist(q, p):
    A = dq_from_transform(_transform(q, p))
    s = screw_parameters(A)
    assert 0.0 <= s.theta <= np.pi
    xi = dq_log(A)
    twist = np.concatenate([s.theta * s.u, s.theta * s.m + s.d * s.u])
    # Below PURE_TRANSLATION_ANGLE the motion is called a translation: its rotation is dropped.
    angle = np.linalg.norm(xi[:3])
    dropped = angle if angle < PURE_TRANSLATION_ANGLE else 0.0
    assert np.abs(twist - xi).max() <= ROUNDING * (1.0 + np.linalg.norm(p)) + dropped
    # u·m = (u·v − d·|u|²)/θ: a few roundings of |v| <= |θ·m| + |d|, divided by θ (1-norms,
    # which do not underflow as the squares in a 2-norm of a tiny m would), and for subnormal
    # numbers a few of their absolute spacing.
    if s.theta > 0.0:
        size = np.abs(s.m).sum() + abs(s.d) / s.theta
        assert abs(s.u @ s.m) <= ROUNDING * size + UNDERFLOW


def test_normalize():
    A = dq_from_transform(_transform((1, 2, 3, 4), (0.1, 0.2, 0.3)))
    noisy = 3.0 * A + 1e-3 * np.r_[np.zeros(4), A[:4]]
    B = dq_normalize(noisy)
    assert np.linalg.norm(B[:4]) == pytest.approx(1.0)
    assert abs(B[:4] @ B[4:]) < 1e-15
    assert np.abs(B - A).max() < 1e-12
    assert np.abs(quat_normalize([0.0, 2.0, 0.0, 0.0]) - [0, 1, 0, 0]).max() == 0.0


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        (lambda: quat_to_matrix([0, 0, 0, 0]), InvalidQuaternionError, "zero quaternion"),
        (lambda: quat_normalize([0, 0, 0, 0]), InvalidQuaternionError, "zero quaternion"),
        (lambda: quat_to_matrix([1, 1, 0, 0]), InvalidQuaternionError, "unit norm"),
        (lambda: quat_mul([1, 0, 0], [1, 0, 0, 0]), InvalidQuaternionError, "shape"),
        (lambda: quat_log([np.nan, 0, 0, 0]), InvalidQuaternionError, "NaN"),
        (lambda: quat_exp([1, 2]), InvalidInputError, "omega must have shape"),
        (lambda: quat_from_matrix(np.diag([1, 1, -1])), InvalidTransformError, "det"),
        (lambda: quat_from_matrix(2 * np.eye(3)), InvalidTransformError, "orthonormal"),
        (lambda: quat_from_matrix(np.eye(4)), InvalidInputError, "shape"),
        (lambda: dq_to_transform(np.zeros(8)), InvalidQuaternionError, "real part Q is the zero"),
        (lambda: dq_to_transform(np.ones(8) / 2), InvalidQuaternionError, "Q·D"),
        (lambda: dq_mul(IDENTITY, np.ones(7)), InvalidQuaternionError, "shape"),
        (lambda: dq_log(np.r_[np.inf, np.zeros(7)]), InvalidQuaternionError, "NaN or inf"),
        (lambda: dq_normalize(np.zeros(8)), InvalidQuaternionError, "zero real part"),
        (lambda: dq_from_transform(np.eye(3)), InvalidTransformError, "shape"),
        (lambda: dq_from_pose([0, 0], [1, 0, 0, 0]), InvalidInputError, "p must have shape"),
        (lambda: dq_from_pose([0, 0, 0], [0, 0, 0, 0]), InvalidQuaternionError, "Q is the zero"),
        (lambda: dq_pow(IDENTITY, np.nan), InvalidInputError, "tau contains NaN"),
        (lambda: dq_exp(np.zeros(3)), InvalidInputError, "twist"),
        (lambda: screw_parameters(np.stack([IDENTITY] * 2)), InvalidQuaternionError, r"\(8,\)"),
    ],
)
def test_bad_input_names_the_problem(call, error, match):
    with pytest.raises(error, match=match):
        call()
    with pytest.raises(ValueError):
        call()
