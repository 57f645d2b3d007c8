"""The weights of the row QP: position, orientation, damping and posture costs."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInputError


@dataclass(frozen=True)
class QpWeights:
    r"""Weights of the differential-IK QP of one row.

    The row's objective is

    .. math::

        \tfrac12 \|W (J dq + e)\|^2 + \tfrac{\lambda}{2}\|dq\|^2
            + \tfrac{w_p}{2}\|dq - dq_{ref}\|^2,
        \qquad W = \mathrm{diag}(w_{pos} I_3, w_{ori} I_3).

    :class:`~sclerp_qp.ik.row_qp.RowQP` maps them onto mink's tasks: ``FrameTask(position_cost
    = position, orientation_cost = orientation)``, ``DampingTask(cost = sqrt(damping))`` and
    ``PostureTask(cost = sqrt(posture))`` (mink's task costs multiply the residual, so a cost
    enters the Hessian squared; ``damping`` and ``posture`` enter it linearly).

    Attributes:
        position: Cost of a metre of end-effector position error, >= 0.
        orientation: Cost of a radian of orientation error, >= 0.
        damping: Levenberg-Marquardt damping on ``dq`` (keeps the QP strictly convex), >= 0.
        posture: Cost of ``dq`` differing from the posture reference ``q_ref - q``; small, so
            that it acts in the task's null space, >= 0.

    Raises:
        InvalidInputError: A weight that is negative, NaN or infinite.
    """

    position: float = 1.0
    orientation: float = 0.5
    damping: float = 1e-6
    posture: float = 1e-3

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            real = isinstance(value, numbers.Real) and not isinstance(value, bool)
            if not (real and math.isfinite(value) and value >= 0.0):
                raise InvalidInputError(
                    f"QpWeights.{f.name} must be a finite number >= 0, got {value!r}"
                )

    @cached_property
    def task(self) -> NDArray:
        """The diagonal of the task weight ``W`` (6,): position, then orientation."""
        return np.array([self.position] * 3 + [self.orientation] * 3)
