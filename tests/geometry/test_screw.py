"""Tests for sclerp_qp.screw: ScLERP against mink, the constant screw, distances and schedules."""

import itertools

import mink
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from mink.lie.utils import get_epsilon

from sclerp_qp.errors import InvalidInputError, InvalidTransformError, UnknownChoiceError
from sclerp_qp.geometry.dualquat import (
    PURE_TRANSLATION_ANGLE,
    dq_from_transform,
    dq_log,
    screw_parameters,
)
from sclerp_qp.geometry.screw import (
    SCHEDULES,
    KinlibSchedule,
    ScrewDistance,
    ScrewMotion,
    SeedSchedule,
    get_schedule,
    sclerp,
    screw_distance,
)

_unit = st.floats(-1.0, 1.0, allow_nan=False)
_quats = st.tuples(_unit, _unit, _unit, _unit).filter(lambda q: np.linalg.norm(q) > 0.1)
_points = st.tuples(*[st.floats(-2.0, 2.0, allow_nan=False)] * 3)
_poses = st.builds(
    lambda q, p: mink.SE3(np.concatenate([np.asarray(q) / np.linalg.norm(q), p])), _quats, _points
)
FAST = settings(max_examples=40, deadline=None)
TAUS = np.linspace(0.0, 1.0, 11)
EPS = np.finfo(float).eps
ROUNDING = 32 * EPS
"""A few dozen roundings, relative to the size of the quantities compared (the worst seen over
tens of thousands of adversarial draws is about 6 eps)."""
MINK_SMALL_ANGLE = np.sqrt(get_epsilon(np.dtype(np.float64)))
"""Below this rotation mink's ``SE3.exp`` and ``SO3.log`` switch to truncated forms."""


def _mink_path(T_start, T_goal, taus) -> np.ndarray:
    g0, g1 = mink.SE3.from_matrix(T_start), mink.SE3.from_matrix(T_goal)
    return np.stack([g0.interpolate(g1, float(t)).as_matrix() for t in taus])


def _mink_path_error(T_start, T_goal, taus) -> np.ndarray:
    """How far :func:`_mink_path` may be from the exact ScLERP at each ``tau``.

    With ``a = τθ`` below :data:`MINK_SMALL_ANGLE`, mink's ``SE3.exp`` takes ``V = R`` for
    ``V = I + ½[aû] + O(a²)`` (the position off by ``½a·τ|v|``), and below ``|q_xyz| < ε`` its
    ``SO3.log`` returns ``ω = 0`` (the rotation off by ``a``, the position by ``½a·|p|``): either
    way at most ``a·(1 + |p|)``, ``p`` the translation between the poses. Above it, ``V``'s
    coefficient ``(1 − cos a)/a²`` loses ``ε/(2a²)`` to cancellation, which moves the position by
    ``ε·τ|v|/(2a) = ε|v|/(2θ)``, with ``|v| = |V(θû)⁻¹ p| <= (1 + θ)|p|``.
    """
    angle, translation = screw_distance(T_start, T_goal)
    a = np.asarray(taus) * angle
    cancellation = EPS * (1.0 + angle) * translation / max(angle, MINK_SMALL_ANGLE)
    return np.where(a < MINK_SMALL_ANGLE, a * (1.0 + translation), cancellation)


def _transform(R=None, p=(0.0, 0.0, 0.0)) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.eye(3) if R is None else R
    T[:3, 3] = p
    return T


def _rotation(axis, angle) -> np.ndarray:
    axis = np.asarray(axis, dtype=float)
    return mink.SO3.exp(angle * axis / np.linalg.norm(axis)).as_matrix()


@FAST
@given(_poses, _poses)
def test_endpoints(g0, g1):
    T0, T1 = g0.as_matrix(), g1.as_matrix()
    assert np.abs(sclerp(T0, T1, 0.0) - T0).max() < 1e-12
    assert np.abs(sclerp(T0, T1, 1.0) - T1).max() < 1e-12


@FAST
@given(_poses, _poses)
def test_equals_mink_interpolate(g0, g1):
    T0, T1 = g0.as_matrix(), g1.as_matrix()
    # A relative turn of exactly pi has two shortest screws; sclerp and mink may pick either.
    assume(screw_distance(T0, T1).angle < np.pi - 1e-6)
    path = sclerp(T0, T1, TAUS)
    assert path.shape == (len(TAUS), 4, 4)
    size = 1.0 + np.linalg.norm(T0[:3, 3]) + np.linalg.norm(T1[:3, 3])
    error = np.abs(path - _mink_path(T0, T1, TAUS)).max(axis=(1, 2))
    assert np.all(error <= ROUNDING * size + _mink_path_error(T0, T1, TAUS))
    error = np.abs(sclerp(T0, T1, 0.37) - _mink_path(T0, T1, [0.37])[0]).max()
    assert error <= ROUNDING * size + _mink_path_error(T0, T1, 0.37)


@pytest.mark.parametrize("delta", [1e-6, 1e-7, -1e-7, -1e-6])
@pytest.mark.parametrize("axis", [(0, 0, 1), (1, -2, 0.5)])
def test_near_pi_rotation_equals_mink(delta, axis):
    T0 = _transform(_rotation((1, 1, 0), 0.4), (0.3, -0.2, 0.5))
    T1 = T0 @ _transform(_rotation(axis, np.pi - delta), (0.1, 0.4, -0.3))
    path = sclerp(T0, T1, TAUS)
    assert np.abs(path - _mink_path(T0, T1, TAUS)).max() < 1e-10
    assert np.abs(path[-1] - T1).max() < 1e-12
    # The shorter way: the rotation angle grows monotonically to π - |delta|.
    angles = [screw_distance(T0, T).angle for T in path]
    assert np.all(np.diff(angles) > 0.0)
    assert angles[-1] == pytest.approx(np.pi - abs(delta), abs=1e-9)


def test_pure_translation_and_pure_rotation():
    R = _rotation((0.2, 0.3, 1.0), 1.1)
    T0 = _transform(R, (0.5, 0.5, 0.2))
    T1 = _transform(R, (-0.1, 0.9, 0.6))
    path = sclerp(T0, T1, TAUS)
    assert np.abs(path - _mink_path(T0, T1, TAUS)).max() < 1e-10
    expected = T0[:3, 3] + TAUS[:, None] * (T1[:3, 3] - T0[:3, 3])
    assert np.abs(path[:, :3, 3] - expected).max() < 1e-12
    assert np.abs(path[:, :3, :3] - R).max() < 1e-12

    T2 = _transform(_rotation((1.0, 0.0, 0.0), 2.0) @ R, (0.5, 0.5, 0.2))
    path = sclerp(T0, T2, TAUS)
    assert np.abs(path - _mink_path(T0, T2, TAUS)).max() < 1e-10
    assert np.abs(path[:, :3, 3] - T0[:3, 3]).max() < 1e-12


def _expm(X: np.ndarray, terms: int = 30) -> np.ndarray:
    """Taylor series of the matrix exponential: an independent reference for |X| of order 1."""
    out, term = np.eye(len(X)), np.eye(len(X))
    for n in range(1, terms):
        term = term @ X / n
        out = out + term
    return out


@pytest.mark.parametrize("angle", [1e-12, 1e-9, 1e-6, 1e-3])
def test_tiny_rotation_equals_exponential(angle):
    # mink's SE3 log/exp lose up to ~0.4 * angle here (3.6e-7 m at 1e-6 rad), so the reference
    # is T_start · expm(τ [ξ]) for a known twist ξ instead.
    u = np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0)
    omega, v = angle * u, np.array([0.4, -1.0, 0.2])
    X = np.zeros((4, 4))
    X[:3, :3] = [[0, -omega[2], omega[1]], [omega[2], 0, -omega[0]], [-omega[1], omega[0], 0]]
    X[:3, 3] = v
    T0 = _transform(_rotation((0.3, 1, 0), 2.0), (0.3, -0.2, 0.5))
    T1 = T0 @ _expm(X)
    reference = np.stack([T0 @ _expm(t * X) for t in TAUS])
    assert np.abs(sclerp(T0, T1, TAUS) - reference).max() < 1e-12


@FAST
@given(_poses, _poses)
def test_poses_lie_on_one_constant_screw(g0, g1):
    path = sclerp(g0.as_matrix(), g1.as_matrix(), TAUS)
    steps = [dq_from_transform(np.linalg.inv(a) @ b) for a, b in itertools.pairwise(path)]
    params = [screw_parameters(A) for A in steps]
    for s in params[1:]:
        assert s.theta == pytest.approx(params[0].theta, abs=1e-9)
        assert s.d == pytest.approx(params[0].d, abs=1e-9)
    # Each step is the same motion in its own moving frame: a tenth of the whole twist.
    twist = ScrewMotion.between(g0.as_matrix(), g1.as_matrix()).twist
    for A in steps:
        assert np.abs(dq_log(A) - twist / 10).max() < 1e-9


@FAST
@given(_poses, _poses)
def test_screw_motion_axis_and_point(g0, g1):
    motion = ScrewMotion.between(g0.as_matrix(), g1.as_matrix())
    T0 = motion.at(0.0)
    assert np.abs(T0 - g0.as_matrix()).max() < 1e-12
    # A point on the world axis slides along it by tau * d; the axis direction is fixed. The
    # point can be far away (|v|/θ for a small turn θ): the rounding scales with its distance.
    # Below PURE_TRANSLATION_ANGLE the motion is called a translation, its turn θ dropped: the
    # start position then moves by τ·V(τω)·v, off the straight line by ½τ²θ|v| <= θ|p|.
    angle, translation = screw_distance(g0.as_matrix(), g1.as_matrix())
    size = 1.0 + np.linalg.norm(motion.point) + np.linalg.norm(g0.translation())
    dropped = angle * translation if angle < PURE_TRANSLATION_ANGLE else 0.0
    for tau in (0.25, 1.0):
        moved = (motion.at(tau) @ np.linalg.inv(T0) @ np.append(motion.point, 1.0))[:3]
        error = np.abs(moved - motion.point - tau * motion.d * motion.axis).max()
        assert error <= ROUNDING * (size + translation) + dropped
    assert motion.theta == pytest.approx(angle, abs=PURE_TRANSLATION_ANGLE)


def test_screw_motion_quaternions_are_continuous():
    T0 = _transform(_rotation((0, 0, 1), 0.2))
    T1 = _transform(_rotation((0, 0, 1), 0.2 + np.pi - 1e-3), (1.0, 0.0, 0.0))
    p, Q = ScrewMotion.between(T0, T1).pose_at(np.linspace(0.0, 1.0, 50))
    assert p.shape == (50, 3) and Q.shape == (50, 4)
    assert np.all(np.sum(Q[:-1] * Q[1:], axis=1) > 0.99)


def test_screw_distance():
    T0 = _transform(_rotation((1, 2, 3), 0.3), (1.0, 2.0, 3.0))
    for angle in (0.0, 1e-8, 0.7, np.pi - 1e-7, np.pi):
        T1 = T0 @ _transform(_rotation((0, 1, 1), angle), (0.0, 3.0, 4.0))
        dist = screw_distance(T0, T1)
        assert isinstance(dist, ScrewDistance)
        assert dist.angle == pytest.approx(angle, abs=1e-12)
        assert dist.translation == pytest.approx(5.0, abs=1e-12)
        assert screw_distance(T1, T0).angle == pytest.approx(angle, abs=1e-12)


_BAD_TRANSFORMS = [
    (_transform(2.0 * np.eye(3)), "orthonormal"),
    (_transform(np.diag([1.0, 1.0, -1.0])), "det"),
    (np.vstack([np.eye(4)[:3], [[0.0, 0.0, 0.1, 1.0]]]), "last row"),
    (np.full((4, 4), np.nan), "NaN"),
    (np.where(np.eye(4) > 0, np.inf, 0.0), "inf"),
    (np.eye(3), "shape"),
    (np.eye(4)[None], "shape"),
]


@pytest.mark.parametrize(("T", "match"), _BAD_TRANSFORMS)
def test_bad_transforms_are_named(T, match):
    with pytest.raises(InvalidTransformError, match=f"T_goal.*{match}|{match}.*T_goal"):
        sclerp(np.eye(4), T, 0.5)
    with pytest.raises(InvalidTransformError, match="T_start"):
        ScrewMotion.between(T, np.eye(4))
    with pytest.raises(ValueError, match="T_b"):
        screw_distance(np.eye(4), T)


@pytest.mark.parametrize(
    ("tau", "match"),
    [
        (-0.1, r"tau must lie in \[0, 1\], got -0.1"),
        (1.5, r"tau must lie in \[0, 1\], got 1.5"),
        ([0.0, 0.5, 1.0 + 1e-9], r"tau must lie in \[0, 1\]"),
        (np.nan, "tau contains NaN"),
        (np.zeros((2, 2)), "tau must be a scalar or a 1-D array"),
        ("half", "tau must be numeric"),
    ],
)
def test_bad_tau_is_named(tau, match):
    with pytest.raises(InvalidInputError, match=match):
        sclerp(np.eye(4), _transform(p=(1.0, 0.0, 0.0)), tau)


def _run_schedule(schedule, T0, T1, max_steps=100_000):
    """The taus a perfectly tracking planner commands: it reaches each target exactly."""
    motion = ScrewMotion.between(T0, T1)
    initial = screw_distance(T0, T1)
    taus = [schedule.initial_tau]
    while taus[-1] < 1.0 and len(taus) < max_steps:
        T = motion.at(taus[-1])
        remaining = screw_distance(T, T1)
        taus.append(schedule.next_tau(taus[-1], remaining, initial, ScrewDistance(0.0, 0.0)))
    return np.array(taus)


@pytest.mark.parametrize(
    ("T1", "label"),
    [
        (_transform(_rotation((0, 1, 0), 1.0), (0.4, 0.1, 0.0)), "screw"),
        (_transform(p=(0.3, 0.0, 0.0)), "pure translation"),
        (_transform(_rotation((0, 1, 0), 1.0)), "pure rotation"),
    ],
)
def test_seed_schedule_increases_to_one(T1, label):
    taus = _run_schedule(SeedSchedule(), np.eye(4), T1)
    assert taus[0] == SeedSchedule().increment
    assert np.all(np.diff(taus) > 0.0), label
    assert taus[-1] == 1.0
    # The steps grow as d shrinks: far fewer than 1 / 0.001 targets.
    assert len(taus) < 1000


def test_seed_schedule_step_is_increment_over_d():
    schedule = SeedSchedule()
    initial = ScrewDistance(1.0, 0.2)
    remaining = ScrewDistance(0.5, 0.05)  # d = (0.5 + 0.25) / 2
    step = ScrewDistance(0.0, 0.0)
    assert schedule.next_tau(0.1, remaining, initial, step) == pytest.approx(0.1 + 0.001 / 0.375)
    assert schedule.next_tau(0.1, ScrewDistance(0.0, 0.0), initial, step) == 1.0
    assert schedule.next_tau(0.1, remaining, ScrewDistance(0.0, 0.0), step) == 1.0
    assert schedule.next_tau(0.999, remaining, initial, step) == 1.0


def test_kinlib_schedule_steps_by_one_hundredth():
    schedule = KinlibSchedule()
    near, far = ScrewDistance(0.1, 0.009), ScrewDistance(0.0, 0.011)
    none = ScrewDistance(1.0, 1.0)
    taus = [schedule.initial_tau]
    while taus[-1] < 1.0:
        taus.append(schedule.next_tau(taus[-1], none, none, near))
    assert taus[0] == 0.01
    assert len(taus) == 100 and taus[-1] == 1.0
    assert np.allclose(np.diff(taus), 0.01, atol=1e-12)
    assert schedule.next_tau(0.3, none, none, far) == 0.3


def test_get_schedule():
    assert get_schedule("seed") is SCHEDULES["seed"]
    assert isinstance(get_schedule("kinlib"), KinlibSchedule)
    custom = KinlibSchedule(increment=0.05)
    assert get_schedule(custom) is custom
    with pytest.raises(UnknownChoiceError, match=r"'fast'.*kinlib, seed"):
        get_schedule("fast")
    with pytest.raises(ValueError, match="step schedule"):
        get_schedule(3)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: SeedSchedule(increment=0.0), "increment"),
        (lambda: SeedSchedule(min_angle=-1.0), "min_angle"),
        (lambda: KinlibSchedule(initial_tau=1.5), "initial_tau"),
        (lambda: KinlibSchedule(max_distance=0.0), "max_distance"),
    ],
)
def test_bad_schedule_parameters(make, match):
    with pytest.raises(InvalidInputError, match=match):
        make()
