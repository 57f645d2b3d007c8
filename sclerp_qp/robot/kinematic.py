"""The Kinematic protocol: what the planners need of a robot (see :class:`sclerp_qp.Robot`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidInputError


class Kinematic(Protocol):
    """What the planners need of a robot (see :class:`sclerp_qp.Robot`)."""

    n: int
    names: tuple[str, ...]
    lower: NDArray
    upper: NDArray
    velocity_limits: NDArray

    def kinematics(self, q: NDArray) -> tuple[NDArray, NDArray]: ...

    def check_q(self, q: ArrayLike, name: str = "q") -> NDArray: ...


PLANNED = ("n", "names", "lower", "upper", "velocity_limits", "kinematics", "check_q")
"""What the planners need of a robot: the attributes of :class:`Kinematic`."""


def check_kinematic(robot: object, needs: Sequence[str] = PLANNED, what: str = "plan") -> None:
    """Refuse a ``robot`` without the attributes ``needs`` (a name, a path, a number...).

    Args:
        robot: What the caller got as the robot.
        needs: The attributes the caller uses.
        what: What the robot is for, in the message (``"plan"``, ``"time a path"``).

    Raises:
        InvalidInputError: Naming what it got and what a robot must have.
    """
    missing = [a for a in needs if not hasattr(robot, a)]
    if missing:
        raise InvalidInputError(
            f"robot must be a sclerp_qp.Robot (or have {', '.join(needs)}) to {what}, got "
            f"{type(robot).__name__} {robot!r:.40}"
        )
