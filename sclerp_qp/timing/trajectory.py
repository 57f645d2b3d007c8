"""A timed joint trajectory: positions, velocities and accelerations against time."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .._checks import as_array, check_positive
from ..errors import InvalidInputError

MAX_SAMPLES = 1_000_000
"""The most samples :meth:`Trajectory.sample` returns (about 180 MB for 7 joints): a smaller
``dt`` for the trajectory's duration is refused before any sample is made."""


@dataclass(frozen=True)
class Profile:
    """A piecewise constant-acceleration motion along piecewise quadratic path pieces.

    Interval k starts at time ``t0[k]`` with path parameter offset ``sigma0[k]`` on its piece
    and path speed ``sd0[k]``, and lasts ``dt[k]`` with constant path acceleration ``u[k]``::

        σ(τ) = sigma0 + sd0 τ + u τ² / 2,   ṡ = sd0 + u τ
        q = a + b σ + c σ²,   q̇ = (b + 2cσ) ṡ,   q̈ = (b + 2cσ) u + 2c ṡ²

    with ``(a, b, c) = coeffs[k]`` the coefficients of the piece the interval lies on.
    """

    t0: NDArray[np.float64]
    dt: NDArray[np.float64]
    sigma0: NDArray[np.float64]
    sd0: NDArray[np.float64]
    u: NDArray[np.float64]
    coeffs: NDArray[np.float64]

    @property
    def duration(self) -> float:
        """The time at the end of the last interval (s)."""
        return float(self.t0[-1] + self.dt[-1]) if len(self.t0) else 0.0

    def scaled(self, k: float) -> Profile:
        """The same motion ``k`` times slower: velocities / k, accelerations / k²."""
        return Profile(
            self.t0 * k, self.dt * k, self.sigma0, self.sd0 / k, self.u / k**2, self.coeffs
        )

    def evaluate(self, t: NDArray[np.float64], interval: NDArray[np.intp] | None = None):
        """``(q, qd, qdd)`` at the times ``t``, each (m, n).

        Args:
            t: Times (s), clipped to ``[0, duration]``.
            interval: The interval of each time (default: the one that holds it).
        """
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        if interval is None:
            interval = np.clip(np.searchsorted(self.t0, t, side="right") - 1, 0, len(self.t0) - 1)
        k = interval
        tau = np.clip(t - self.t0[k], 0.0, self.dt[k])[:, None]
        u, sd0 = self.u[k][:, None], self.sd0[k][:, None]
        sigma = self.sigma0[k][:, None] + tau * (sd0 + 0.5 * u * tau)
        sd = sd0 + u * tau
        a, b, c = self.coeffs[k, 0], self.coeffs[k, 1], self.coeffs[k, 2]
        dq = b + 2.0 * c * sigma
        return a + sigma * (b + sigma * c), dq * sd, dq * u + 2.0 * c * sd**2

    def extremes(self, points: int = 9) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Per joint, the largest |q̇| and |q̈| over ``points`` times of every interval
        (its two ends included, each evaluated on the interval itself)."""
        frac = np.linspace(0.0, 1.0, points)
        k = np.repeat(np.arange(len(self.t0)), points)
        t = self.t0[k] + np.tile(frac, len(self.t0)) * self.dt[k]
        _, qd, qdd = self.evaluate(t, k)
        return np.abs(qd).max(axis=0), np.abs(qdd).max(axis=0)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A time-parameterised joint path from :func:`sclerp_qp.time_parameterize`.

    The motion starts and ends at rest. Between the rows it follows the rows' polyline with its
    corners rounded (within ``max_path_deviation`` of it), and it stops at a row only where the
    path turns back (``stops``).

    Attributes:
        t: (N,) the time of each row of the path (s); ``t[0] = 0``, ``t[-1] = duration``.
        q: (N, n) the trajectory's position at ``t`` (rad or m): the rows themselves at the first
            and last row and at stops, elsewhere within ``max_path_deviation`` of them.
        qd: (N, n) velocities at ``t`` (rad/s or m/s).
        qdd: (N, n) accelerations at ``t`` (rad/s² or m/s²), the limit from later times where
            the acceleration jumps.
        duration: The total time (s).
        names: The joint names.
        velocity_limits: The limits the trajectory keeps: the robot's times ``velocity_scale``.
        acceleration_limits: The robot's acceleration limits times ``acceleration_scale``.
        lower_bound: The rest-to-rest bang-bang time of the slowest joint over its total travel
            (s): no trajectory within these limits is faster.
        max_path_deviation: The largest joint-space distance of the motion from the polyline of
            the rows (rad or m, Euclidean over the joints).
        stops: Times (s) inside the motion where it comes to rest (the path turns back there).
        solve_seconds: Wall-clock time of the parameterisation.
        resolves: How often the limits had to be tightened after toppra's solution was checked.
        warning: Empty, or why the trajectory should not be run as is (rows outside the joint
            limits, e.g. a ``pinv`` path).
        profile: The motion between the rows (what :meth:`at` and :meth:`sample` evaluate).

    Trajectories compare (and hash) by identity.
    """

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd: NDArray[np.float64]
    duration: float
    names: tuple[str, ...]
    velocity_limits: NDArray[np.float64]
    acceleration_limits: NDArray[np.float64]
    lower_bound: float
    max_path_deviation: float
    stops: tuple[float, ...] = ()
    solve_seconds: float = 0.0
    resolves: int = 0
    warning: str = ""
    profile: Profile | None = field(default=None, repr=False, compare=False)

    @property
    def optimality_ratio(self) -> float:
        """``duration / lower_bound`` (1 is unbeatable; nan for a motionless path)."""
        return self.duration / self.lower_bound if self.lower_bound > 0.0 else math.nan

    def at(self, t) -> tuple[NDArray, NDArray, NDArray]:
        """``(q, qd, qdd)`` at the times ``t`` (s, clipped to ``[0, duration]``), each (m, n).

        Raises:
            InvalidInputError: If ``t`` is not finite real numbers (a number or a 1-D array).
        """
        t = np.atleast_1d(as_array(t, "t (s)"))
        if t.ndim != 1:
            raise InvalidInputError(f"t must be a number or a 1-D array of times, got {t.shape}")
        if self.profile is None or not len(self.profile.t0):
            rows = np.repeat(self.q[:1], len(t), axis=0)
            return rows, np.zeros_like(rows), np.zeros_like(rows)
        return self.profile.evaluate(t)

    def sample(self, dt: float) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """The motion on a uniform grid: ``(t, q, qd, qdd)``, t = 0, dt, 2 dt, ..., duration.

        The last sample is at ``duration`` exactly (closer than ``dt`` to the one before it
        when dt does not divide the duration).

        Raises:
            InvalidInputError: If ``dt`` is not a positive finite number, or would give more than
                :data:`MAX_SAMPLES` samples (the message names the smallest ``dt`` allowed).
        """
        dt = check_positive(dt, "dt", " of seconds")
        if self.duration / dt + 2.0 > MAX_SAMPLES:
            raise InvalidInputError(
                f"dt = {dt:.3g} s would sample the {self.duration:.4g} s trajectory "
                f"{self.duration / dt:.3g} times; at most {MAX_SAMPLES} samples: dt >= "
                f"{self.duration / (MAX_SAMPLES - 2):.3g} s"
            )
        count = math.floor(self.duration / dt + 1e-9)
        t = np.arange(count + 1) * dt
        if self.duration - t[-1] > 1e-9 * max(dt, self.duration):
            t = np.append(t, self.duration)
        else:
            t[-1] = self.duration
        return (t, *self.at(t))
