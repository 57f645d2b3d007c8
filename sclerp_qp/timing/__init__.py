"""Timing planned paths: toppra time-optimal parameterisation within joint limits."""

from .parameterize import bang_bang_time, time_parameterize
from .trajectory import Trajectory

__all__ = ["Trajectory", "bang_bang_time", "time_parameterize"]
