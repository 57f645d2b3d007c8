"""sclerp_qp: screw linear interpolation (ScLERP) for robot arms, each step a QP.

Scalar-first quaternions ``(w, x, y, z)`` throughout; SI units (metres, radians).
"""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import (
    InvalidConfigurationError,
    InvalidInputError,
    InvalidObstacleError,
    InvalidQuaternionError,
    InvalidRobotError,
    InvalidTransformError,
    SclerpQPError,
    UnknownChoiceError,
)
from .result import LimitViolation, PlanResult, Status
from .screw import (
    KinlibSchedule,
    ScrewDistance,
    ScrewMotion,
    SeedSchedule,
    StepSchedule,
    get_schedule,
    sclerp,
    screw_distance,
)

__all__ = [
    "InvalidConfigurationError",
    "InvalidInputError",
    "InvalidObstacleError",
    "InvalidQuaternionError",
    "InvalidRobotError",
    "InvalidTransformError",
    "KinlibSchedule",
    "LimitViolation",
    "PlanResult",
    "SclerpQPError",
    "ScrewDistance",
    "ScrewMotion",
    "SeedSchedule",
    "Status",
    "StepSchedule",
    "UnknownChoiceError",
    "__version__",
    "get_schedule",
    "sclerp",
    "screw_distance",
]
