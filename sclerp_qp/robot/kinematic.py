"""The Kinematic protocol: what the planners need of a robot (see :class:`sclerp_qp.Robot`)."""

from __future__ import annotations

from typing import Protocol

from numpy.typing import ArrayLike, NDArray


class Kinematic(Protocol):
    """What the planners need of a robot (see :class:`sclerp_qp.Robot`)."""

    n: int
    names: tuple[str, ...]
    lower: NDArray
    upper: NDArray
    velocity_limits: NDArray

    def kinematics(self, q: NDArray) -> tuple[NDArray, NDArray]: ...

    def check_q(self, q: ArrayLike, name: str = "q") -> NDArray: ...
