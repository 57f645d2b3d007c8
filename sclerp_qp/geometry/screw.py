"""Screw linear interpolation (ScLERP) between two poses, and the step-size schedules along it.

The screw motion from ``T_start`` to ``T_goal`` is

    T(τ) = T_start · exp(τ · log(T_start⁻¹ · T_goal)),    τ in [0, 1],

computed with unit dual quaternions as ``A(τ) = A_start ⊗ (A_start* ⊗ A_goal)^τ``, the shorter way
round (the relative rotation turns by at most π). It equals mink's ``SE3.interpolate`` to ~1e-15
except below ~1e-5 rad, where mink's small-angle branch (``V ≈ R``) is off by about ½·θ·|v|.
Every pose on it lies on one constant screw: equal steps in τ are equal rigid motions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import as_array, as_transform
from ..errors import InvalidInputError, UnknownChoiceError
from .dualquat import (
    ScrewParameters,
    _dq_conj,
    _dq_from_transform,
    _dq_log,
    _dq_mul,
    _dq_to_pose,
    _dq_to_transform,
    _screw_parameters,
    _sinc,
    _sinc_derivative_over_a,
)
from .so3 import rotation_angle

_TAU_ROUNDING = 1e-9


@dataclass(frozen=True, eq=False)
class ScrewMotion:
    """The constant screw motion from ``T_start`` to ``T_goal``, its logarithm computed once.

    Build it with :meth:`between`; sample it with :meth:`at` (no input checks, vectorised over
    ``tau``), which is what a planner's inner loop should call.

    With ``(φ, ψ) = ξ/2`` and ``a = |τ|·|φ|``, the power of the relative motion is
    ``C(τ) = exp(τ(φ + εψ)) = cos a + s·τ·(φ + εψ) − ε·s·τ²·(φ·ψ) + ε·k·τ³·(φ·ψ)·φ`` with
    ``s = sin(a)/a`` and ``k = (a cos a − sin a)/a³`` (well conditioned for every angle). So
    ``A(τ) = A_start ⊗ C(τ) = c(τ) @ B`` with four coefficients ``c(τ)`` and a fixed 4x8 ``B``,
    and since ``T`` is a quadratic form in ``A``, ``T(τ) = (c ⊗ c) @ N`` with a fixed 16x16 ``N``:
    both are precomputed here.

    Attributes:
        A_start: Unit dual quaternion of ``T_start``, shape (8,).
        twist: Twist ``ξ = (ω, v)`` of ``T_start⁻¹ T_goal`` in the start frame, shorter way
            (``|ω| = theta <= π``), shape (6,); ``T(τ) = T_start · exp([τ ξ])``.
    """

    A_start: NDArray
    twist: NDArray
    _half_angle: float = field(init=False, repr=False)
    _B: NDArray = field(init=False, repr=False)
    _N: NDArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        phi, psi = 0.5 * self.twist[:3], 0.5 * self.twist[3:]
        phi_psi = float(phi @ psi)
        C = np.zeros((4, 8))
        C[0, 0] = 1.0  # times cos a
        C[1, 1:4], C[1, 5:] = phi, psi  # times s·τ
        C[2, 4] = -phi_psi  # times s·τ²
        C[3, 5:] = phi_psi * phi  # times k·τ³
        B = _dq_mul(self.A_start, C)
        # Polarise the quadratic form A -> T(A): N[a, b] = (T(B_a + B_b) − T(B_a) − T(B_b)) / 2,
        # where T(B_a) = T(2 B_a) / 4 is the diagonal of the first term.
        T_sum = _homogeneous_transform(B[:, None, :] + B[None, :, :])
        T_one = 0.25 * T_sum[np.arange(4), np.arange(4)]
        N = 0.5 * (T_sum - T_one[:, None] - T_one[None, :])
        object.__setattr__(self, "_half_angle", float(np.linalg.norm(phi)))
        object.__setattr__(self, "_B", B)
        object.__setattr__(self, "_N", N.reshape(16, 16))

    @classmethod
    def between(cls, T_start: ArrayLike, T_goal: ArrayLike) -> ScrewMotion:
        """The screw motion from ``T_start`` to ``T_goal`` (both 4x4 rigid, world frame).

        Raises:
            InvalidTransformError: If either transform is not rigid, finite and 4x4.
        """
        A_start = _dq_from_transform(as_transform(T_start, "T_start"))
        A_goal = _dq_from_transform(as_transform(T_goal, "T_goal"))
        return cls(A_start=A_start, twist=_dq_log(_dq_mul(_dq_conj(A_start), A_goal)))

    def _coefficients(self, tau: ArrayLike) -> NDArray:
        """``c(τ) = (cos a, s·τ, s·τ², k·τ³)``, shape (4,) or (k, 4)."""
        if np.ndim(tau) == 0:
            t = float(tau)  # type: ignore[arg-type]
            a = abs(t) * self._half_angle
            s = _sinc(a)
            return np.array([math.cos(a), s * t, s * t * t, _sinc_derivative_over_a(a) * t**3])
        t = np.asarray(tau, dtype=float)
        a = np.abs(t) * self._half_angle
        s = _sinc(a)
        k = _sinc_derivative_over_a(a)
        return np.stack([np.cos(a), s * t, s * t * t, k * t**3], axis=-1)

    def dual_quaternion_at(self, tau: ArrayLike) -> NDArray:
        """``A(τ) = A_start ⊗ exp(τ ξ)``, (8,) or (k, 8); continuous in ``τ`` (no sign flips)."""
        return np.einsum("...i,ij->...j", self._coefficients(tau), self._B)  # as in :meth:`at`

    def at(self, tau: ArrayLike) -> NDArray:
        """The pose ``T(τ)``: (4, 4) for a scalar ``tau``, (k, 4, 4) for an array of k values.

        Not checked: ``tau`` outside [0, 1] extrapolates along the same screw.
        """
        c = self._coefficients(tau)
        cc = (c[..., :, None] * c[..., None, :]).reshape(*c.shape[:-1], 16)
        # einsum, not BLAS: the poses do not depend on BLAS's thread count (a (k, 16) x (16, 16)
        # product split over threads gave other last digits), so a plan is the same in any worker
        return np.einsum("...i,ij->...j", cc, self._N).reshape(*c.shape[:-1], 4, 4)

    def pose_at(self, tau: ArrayLike) -> tuple[NDArray, NDArray]:
        """Position ``p(τ)`` (..., 3) and unit quaternion ``Q(τ)`` (..., 4), continuous in ``τ``."""
        return _dq_to_pose(self.dual_quaternion_at(tau))

    @property
    def screw(self) -> ScrewParameters:
        """The screw of ``T_start⁻¹ T_goal`` in the start frame (see :class:`ScrewParameters`)."""
        return _screw_parameters(self.twist)

    @property
    def theta(self) -> float:
        """Total rotation angle about the screw axis (rad), in [0, π]."""
        return self.screw.theta

    @property
    def d(self) -> float:
        """Total translation along the screw axis (m); for a pure translation, its length."""
        return self.screw.d

    @property
    def axis(self) -> NDArray:
        """Unit direction of the screw axis in the world frame, shape (3,)."""
        R_start = _dq_to_transform(self.A_start)[:3, :3]
        return R_start @ self.screw.u

    @property
    def point(self) -> NDArray:
        """The point of the screw axis nearest the start position (world frame, m), shape (3,).

        For a pure translation it is the start position itself.
        """
        s = self.screw
        return (_dq_to_transform(self.A_start) @ np.append(np.cross(s.u, s.m), 1.0))[:3]


def _homogeneous_transform(A: NDArray) -> NDArray:
    """``T(A)`` as a quadratic form in ``A`` (..., 8), flattened (..., 16): ``T33 = |Q|²``."""
    T = _dq_to_transform(A)
    T[..., 3, 3] = np.sum(A[..., :4] ** 2, axis=-1)
    return T.reshape(*A.shape[:-1], 16)


def sclerp(T_start: ArrayLike, T_goal: ArrayLike, tau: ArrayLike) -> NDArray:
    """The pose at ``tau`` on the screw motion from ``T_start`` to ``T_goal`` (ScLERP).

    Args:
        T_start: Start pose, a 4x4 rigid transform (e.g. ``T_world_ee`` at ``q_start``).
        T_goal: Goal pose, a 4x4 rigid transform in the same frame.
        tau: Fraction of the motion in [0, 1], a scalar or a 1-D array of k values.

    Returns:
        ``T_start · exp(tau · log(T_start⁻¹ T_goal))``: (4, 4), or (k, 4, 4) for an array.

    Raises:
        InvalidTransformError: If a transform is not rigid, finite and 4x4.
        InvalidInputError: If ``tau`` is not finite, not a scalar or 1-D, or outside [0, 1].
    """
    motion = ScrewMotion.between(T_start, T_goal)
    t = as_array(tau, "tau")
    if t.ndim > 1:
        raise InvalidInputError(f"tau must be a scalar or a 1-D array, got shape {t.shape}")
    if np.any((t < 0.0) | (t > 1.0)):
        bad = t[(t < 0.0) | (t > 1.0)].flat[0]
        raise InvalidInputError(f"tau must lie in [0, 1], got {bad:g}")
    return motion.at(t)


class ScrewDistance(NamedTuple):
    """How far apart two poses are, as the seed's step-size rule measures it.

    Attributes:
        angle: Rotation angle of ``R_a^T R_b`` (rad), in [0, π].
        translation: Distance between the positions ``|p_b − p_a|`` (m).
    """

    angle: float
    translation: float


def screw_distance(T_a: ArrayLike, T_b: ArrayLike) -> ScrewDistance:
    """The rotation angle and translation of the relative motion ``T_a⁻¹ T_b``.

    ``|p_b − p_a|`` is also the translation of ``T_a⁻¹ T_b`` (rotating a vector keeps its length).

    Raises:
        InvalidTransformError: If a transform is not rigid, finite and 4x4.
    """
    Ta = as_transform(T_a, "T_a")
    Tb = as_transform(T_b, "T_b")
    angle = float(rotation_angle(Ta[:3, :3].T @ Tb[:3, :3]))
    return ScrewDistance(angle, float(np.linalg.norm(Tb[:3, 3] - Ta[:3, 3])))


class StepSchedule(Protocol):
    """How far along the screw (``tau``) the next target of a planner lies.

    A planner commands ``T(initial_tau)`` first, then after each step ``T(next_tau(...))``.
    """

    @property
    def initial_tau(self) -> float:
        """The ``tau`` of the first target, in (0, 1]."""
        ...

    def next_tau(
        self, tau: float, remaining: ScrewDistance, initial: ScrewDistance, step: ScrewDistance
    ) -> float:
        """The ``tau`` of the next target, in [tau, 1].

        Args:
            tau: The ``tau`` of the target just commanded.
            remaining: From the pose reached to the goal.
            initial: From the start pose to the goal.
            step: From the pose reached to the target just commanded.
        """
        ...


@dataclass(frozen=True)
class SeedSchedule:
    """The seed paper's rule: ``tau += increment / d``, ``d = (Δθ + Δp) / 2``.

    ``Δθ = remaining.angle / initial.angle`` and ``Δp = remaining.translation /
    initial.translation`` are the normalised remaining rotation and translation; ``d`` shrinks
    towards the goal, so the steps grow. A move whose initial rotation (translation) is below
    ``min_angle`` (``min_translation``) leaves that term out of the mean: its ratio would only
    amplify tracking noise. When neither term is left, or ``d`` is 0, the next ``tau`` is 1.

    The paper does not give a starting value; ``initial_tau = increment`` is the first update from
    ``tau = 0`` with ``d = 1``.

    Attributes:
        increment: The 0.001 of the paper.
        min_angle: Smallest initial rotation (rad) that counts.
        min_translation: Smallest initial translation (m) that counts.
    """

    increment: float = 0.001
    min_angle: float = 1e-3
    min_translation: float = 1e-4

    def __post_init__(self) -> None:
        if not 0.0 < self.increment <= 1.0:
            raise InvalidInputError(f"increment must lie in (0, 1], got {self.increment}")
        if self.min_angle < 0.0 or self.min_translation < 0.0:
            raise InvalidInputError("min_angle and min_translation must be >= 0")

    @property
    def initial_tau(self) -> float:
        """``increment``."""
        return self.increment

    def next_tau(
        self, tau: float, remaining: ScrewDistance, initial: ScrewDistance, step: ScrewDistance
    ) -> float:
        """``min(tau + increment / d, 1)``; see the class docstring."""
        del step
        terms = []
        if initial.angle >= self.min_angle:
            terms.append(remaining.angle / initial.angle)
        if initial.translation >= self.min_translation:
            terms.append(remaining.translation / initial.translation)
        d = float(np.mean(terms)) if terms else 0.0
        if d <= 0.0:
            return 1.0
        return _clip_tau(tau + self.increment / d)


@dataclass(frozen=True)
class KinlibSchedule:
    """The authors' C++ code (kinlib): start at 0.01, ``tau += 0.01`` once the target is close.

    ``tau`` advances by ``increment`` when the target just commanded is less than
    ``max_distance`` away from the pose reached (``step.translation``), and stays otherwise.

    Attributes:
        initial_tau: The first target's ``tau``.
        increment: Added to ``tau`` when the target is close.
        max_distance: "Close" (m).
    """

    initial_tau: float = 0.01
    increment: float = 0.01
    max_distance: float = 0.01

    def __post_init__(self) -> None:
        if not 0.0 < self.initial_tau <= 1.0:
            raise InvalidInputError(f"initial_tau must lie in (0, 1], got {self.initial_tau}")
        if not 0.0 < self.increment <= 1.0:
            raise InvalidInputError(f"increment must lie in (0, 1], got {self.increment}")
        if self.max_distance <= 0.0:
            raise InvalidInputError(f"max_distance must be > 0, got {self.max_distance}")

    def next_tau(
        self, tau: float, remaining: ScrewDistance, initial: ScrewDistance, step: ScrewDistance
    ) -> float:
        """``min(tau + increment, 1)`` if ``step.translation < max_distance``, else ``tau``."""
        del remaining, initial
        if step.translation < self.max_distance:
            return _clip_tau(tau + self.increment)
        return tau


def _clip_tau(tau: float) -> float:
    # Round sums such as 100 x 0.01 = 1.0000000000000007 (or 0.9999999999999999) to exactly 1.
    return 1.0 if tau >= 1.0 - _TAU_ROUNDING else max(float(tau), 0.0)


SCHEDULES: dict[str, StepSchedule] = {"seed": SeedSchedule(), "kinlib": KinlibSchedule()}
"""The named step-size schedules."""


def get_schedule(schedule: str | StepSchedule) -> StepSchedule:
    """The schedule named ``schedule`` in :data:`SCHEDULES`, or ``schedule`` itself if it is one.

    Raises:
        UnknownChoiceError: If ``schedule`` is neither a known name nor a schedule object.
    """
    if isinstance(schedule, str):
        if schedule not in SCHEDULES:
            raise UnknownChoiceError("step schedule", schedule, SCHEDULES)
        return SCHEDULES[schedule]
    if hasattr(schedule, "next_tau") and hasattr(schedule, "initial_tau"):
        return schedule
    raise UnknownChoiceError("step schedule", schedule, SCHEDULES)
