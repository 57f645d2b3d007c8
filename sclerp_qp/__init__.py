"""sclerp_qp: screw linear interpolation (ScLERP) for robot arms, each step a QP.

Scalar-first quaternions ``(w, x, y, z)`` throughout; SI units (metres, radians).
"""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import (
    InvalidConfigurationError,
    InvalidInputError,
    InvalidObstacleError,
    InvalidPathError,
    InvalidQuaternionError,
    InvalidRobotError,
    InvalidTransformError,
    MissingDependencyError,
    SclerpQPError,
    TimingError,
    UnknownChoiceError,
)
from .geometry import dualquat
from .geometry.screw import (
    KinlibSchedule,
    ScrewDistance,
    ScrewMotion,
    SeedSchedule,
    StepSchedule,
    get_schedule,
    sclerp,
    screw_distance,
)
from .ik.collision import ObstacleAvoidance
from .planning.backends import BACKENDS
from .planning.batch import plan_many
from .planning.cartesian.planner import plan_path
from .planning.cartesian.result import FailureReason, PathFailure, PathResult
from .planning.options import PlanOptions, Progress
from .planning.path.problem import OptimizerOptions
from .planning.planner import METHODS, plan, plan_sequence
from .planning.result import LimitViolation, PlanResult, Repair, Status
from .robot import bundled as robots
from .robot import dh
from .robot.obstacles import Box, Capsule, Sphere
from .robot.robot import Robot
from .timing import Trajectory, bang_bang_time, time_parameterize

__all__ = [
    "BACKENDS",
    "METHODS",
    "Box",
    "Capsule",
    "FailureReason",
    "InvalidConfigurationError",
    "InvalidInputError",
    "InvalidObstacleError",
    "InvalidPathError",
    "InvalidQuaternionError",
    "InvalidRobotError",
    "InvalidTransformError",
    "KinlibSchedule",
    "LimitViolation",
    "MissingDependencyError",
    "ObstacleAvoidance",
    "OptimizerOptions",
    "PathFailure",
    "PathResult",
    "PlanOptions",
    "PlanResult",
    "Progress",
    "Repair",
    "Robot",
    "SclerpQPError",
    "ScrewDistance",
    "ScrewMotion",
    "SeedSchedule",
    "Sphere",
    "Status",
    "StepSchedule",
    "TimingError",
    "Trajectory",
    "UnknownChoiceError",
    "__version__",
    "bang_bang_time",
    "dh",
    "dualquat",
    "get_schedule",
    "plan",
    "plan_many",
    "plan_path",
    "plan_sequence",
    "robots",
    "sclerp",
    "screw_distance",
    "time_parameterize",
]
