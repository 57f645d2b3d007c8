"""The exception tree of sclerp_qp.

Every error the package raises on purpose derives from :class:`SclerpQPError`. Errors caused by
bad input also derive from :class:`ValueError`, so ``except ValueError`` keeps working for callers
that do not know this package. Messages name what is wrong and, where there is a finite set of
valid choices, list them.

A goal that is merely out of reach is *not* an error: the planner reports it in the result's
status. Exceptions are for input that cannot mean anything.
"""

from __future__ import annotations

from collections.abc import Iterable


class SclerpQPError(Exception):
    """Base class of every exception raised by sclerp_qp."""


class InvalidInputError(SclerpQPError, ValueError):
    """An argument has the wrong shape, a non-finite entry, or a value outside its domain."""


class InvalidTransformError(InvalidInputError):
    """A 4x4 matrix is not a rigid transform (R orthonormal with det +1, last row 0 0 0 1)."""


class InvalidQuaternionError(InvalidInputError):
    """A quaternion or dual quaternion is zero, non-finite, or not of unit norm."""


class InvalidRobotError(InvalidInputError):
    """A robot description (screws, limits, model file, site) is inconsistent or incomplete."""


class InvalidConfigurationError(InvalidInputError):
    """A joint configuration has the wrong length, a non-finite entry, or leaves the limits."""


class InvalidObstacleError(InvalidInputError):
    """An obstacle primitive has a non-positive size or a non-finite parameter."""


class MissingDependencyError(SclerpQPError, ImportError):
    """An optional dependency a feature needs is not installed (the message names the extra)."""


class UnknownChoiceError(InvalidInputError):
    """A name (method, solver, robot, schedule, site) is not one of the valid choices."""

    def __init__(self, what: str, got: object, valid: Iterable[str]) -> None:
        self.what = what
        self.got = got
        self.valid = sorted(valid)
        super().__init__(f"unknown {what} {got!r}; valid choices: {', '.join(self.valid)}")


class InvalidPathError(InvalidInputError):
    """A path to time is empty, not a joint path of the robot, or has a non-finite entry."""


class TimingError(SclerpQPError):
    """toppra found no time parameterisation of a valid path (a numerical failure)."""


class AssumedLimitsWarning(UserWarning):
    """A robot model gives no speed or acceleration limit for some joints: defaults stand in
    (``robot.assumed_limits`` names them)."""
