"""Obstacles: static primitives in the base frame, and adding them to a robot's MuJoCo model.

Frames: every obstacle is given in the world (base) frame in metres, like ``T_world_ee``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import as_array, as_transform, check_positive, shown
from ..errors import InvalidInputError, InvalidObstacleError
from .mjcf import ENVIRONMENT_CONAFFINITY, ENVIRONMENT_CONTYPE, mjcf_numbers

OBSTACLE_RGBA = (0.30, 0.60, 0.85, 0.6)
"""Colour of the obstacle geoms added to a model."""

SCENE = "scene"
"""An ``obstacles`` entry meaning every static collision geom already in the robot's model."""

# --- primitives ---------------------------------------------------------------------------------


MAX_EXTENT = 1e6
"""Largest obstacle coordinate or size (m) accepted; MuJoCo's distances lose meaning beyond."""


def _point(x: ArrayLike, name: str) -> tuple[float, float, float]:
    try:
        p = as_array(x, name, (3,))
    except InvalidInputError as exc:
        raise InvalidObstacleError(str(exc)) from None
    if np.abs(p).max() > MAX_EXTENT:
        raise InvalidObstacleError(f"{name} must lie within {MAX_EXTENT:g} m, got {p.tolist()}")
    return tuple(float(v) for v in p)  # type: ignore[return-value]


def _positive(x: object, name: str) -> float:
    try:
        value = check_positive(x, name)
    except InvalidInputError:
        raise InvalidObstacleError(
            f"{name} must be a positive finite number (m), got {shown(x)}"
        ) from None
    if value > MAX_EXTENT:
        raise InvalidObstacleError(f"{name} must be at most {MAX_EXTENT:g} m, got {value!r}")
    return value


def _name(name: object, kind: str) -> str:
    if not isinstance(name, str):
        raise InvalidObstacleError(f"{kind} name must be a string, got {type(name).__name__}")
    return name


@dataclass(frozen=True)
class Sphere:
    """A ball in the base frame.

    Attributes:
        center: Centre (m), base frame.
        radius: Radius (m), positive.
        name: The geom's name in the planning model (default ``obstacle<i>``).
    """

    center: tuple[float, float, float]
    radius: float
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _point(self.center, "Sphere center"))
        object.__setattr__(self, "radius", _positive(self.radius, "Sphere radius"))
        object.__setattr__(self, "name", _name(self.name, "Sphere"))

    def geom(self) -> dict[str, object]:
        """The MuJoCo geom's type, size and placement (keywords of ``MjsBody.add_geom``)."""
        return {
            "type": mujoco.mjtGeom.mjGEOM_SPHERE,
            "size": [self.radius, 0, 0],
            "pos": list(self.center),
        }

    def mjcf(self) -> dict[str, str]:
        """The geom's MJCF attributes (type, size, placement)."""
        return {
            "type": "sphere",
            "size": mjcf_numbers(self.radius),
            "pos": mjcf_numbers(self.center),
        }


@dataclass(frozen=True)
class Box:
    """A box in the base frame: ``R_world_box`` (default identity) about its centre.

    Attributes:
        center: Centre (m), base frame.
        half_sizes: Half extents along the box's own x, y, z axes (m), each positive.
        rotation: ``R_world_box`` as a 3x3 rotation matrix, or None for the identity.
        name: The geom's name in the planning model (default ``obstacle<i>``).
    """

    center: tuple[float, float, float]
    half_sizes: tuple[float, float, float]
    rotation: tuple[tuple[float, ...], ...] | None = None
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _point(self.center, "Box center"))
        half = _point(self.half_sizes, "Box half_sizes")
        for axis, h in zip("xyz", half, strict=True):
            if h <= 0.0:
                raise InvalidObstacleError(
                    f"Box half_sizes must be positive (m); the {axis} half size is {h!r}"
                )
        object.__setattr__(self, "half_sizes", half)
        if self.rotation is not None:
            try:
                R = as_array(self.rotation, "Box rotation", (3, 3))
                T = np.eye(4)
                T[:3, :3] = R
                as_transform(T, "Box rotation")
            except InvalidInputError as exc:
                raise InvalidObstacleError(str(exc)) from None
            object.__setattr__(self, "rotation", tuple(tuple(float(v) for v in r) for r in R))
        object.__setattr__(self, "name", _name(self.name, "Box"))

    @property
    def R(self) -> NDArray[np.float64]:
        """``R_world_box`` (3x3)."""
        return np.eye(3) if self.rotation is None else np.array(self.rotation)

    def quat(self) -> NDArray[np.float64]:
        """``R_world_box`` as a scalar-first unit quaternion."""
        q = np.empty(4)
        mujoco.mju_mat2Quat(q, self.R.flatten())
        return q

    def geom(self) -> dict[str, object]:
        """The MuJoCo geom's type, size and placement (keywords of ``MjsBody.add_geom``)."""
        return {
            "type": mujoco.mjtGeom.mjGEOM_BOX,
            "size": list(self.half_sizes),
            "pos": list(self.center),
            "quat": self.quat().tolist(),
        }

    def mjcf(self) -> dict[str, str]:
        """The geom's MJCF attributes (type, size, placement)."""
        attributes = {
            "type": "box",
            "size": mjcf_numbers(self.half_sizes),
            "pos": mjcf_numbers(self.center),
        }
        if self.rotation is not None:
            attributes["quat"] = mjcf_numbers(self.quat())
        return attributes


@dataclass(frozen=True)
class Capsule:
    """A capsule in the base frame: the points within ``radius`` of the segment ``p0 p1``.

    Attributes:
        p0: One end of the axis segment (m), base frame.
        p1: The other end (m), distinct from ``p0``.
        radius: Radius (m), positive.
        name: The geom's name in the planning model (default ``obstacle<i>``).
    """

    p0: tuple[float, float, float]
    p1: tuple[float, float, float]
    radius: float
    name: str = ""

    def __post_init__(self) -> None:
        p0, p1 = _point(self.p0, "Capsule p0"), _point(self.p1, "Capsule p1")
        if math.dist(p0, p1) < 1e-9:
            raise InvalidObstacleError(
                f"Capsule p0 and p1 coincide at {list(p0)}; give distinct ends or use a Sphere"
            )
        object.__setattr__(self, "p0", p0)
        object.__setattr__(self, "p1", p1)
        object.__setattr__(self, "radius", _positive(self.radius, "Capsule radius"))
        object.__setattr__(self, "name", _name(self.name, "Capsule"))

    def geom(self) -> dict[str, object]:
        """The MuJoCo geom's type, size and placement (keywords of ``MjsBody.add_geom``)."""
        return {
            "type": mujoco.mjtGeom.mjGEOM_CAPSULE,
            "size": [self.radius, 0, 0],
            "fromto": [*self.p0, *self.p1],
        }

    def mjcf(self) -> dict[str, str]:
        """The geom's MJCF attributes (type, size, placement)."""
        return {
            "type": "capsule",
            "size": mjcf_numbers(self.radius),
            "fromto": mjcf_numbers([*self.p0, *self.p1]),
        }


Obstacle = Sphere | Box | Capsule
"""A primitive obstacle."""

PRIMITIVES = (Sphere, Box, Capsule)


def check_obstacles(obstacles: object) -> tuple[Obstacle | str, ...]:
    """``obstacles`` as a tuple of primitives and scene geom names; raise naming a bad entry.

    Raises:
        InvalidObstacleError: If ``obstacles`` is not a sequence, or an entry is neither a
            primitive nor a string, or two primitives share a name.
    """
    if isinstance(obstacles, (str, *PRIMITIVES)):
        obstacles = (obstacles,)
    try:
        entries = tuple(obstacles)  # type: ignore[arg-type]
    except TypeError:
        raise InvalidObstacleError(
            f"obstacles must be a sequence of Sphere, Box, Capsule or geom names, "
            f"got {type(obstacles).__name__}"
        ) from None
    names = []
    for i, entry in enumerate(entries):
        if not isinstance(entry, (str, *PRIMITIVES)):
            raise InvalidObstacleError(
                f"obstacles[{i}] must be a Sphere, Box, Capsule or the name of a geom in the "
                f"model, got {type(entry).__name__}"
            )
        if not isinstance(entry, str) and entry.name:
            if entry.name in names:
                raise InvalidObstacleError(f"two obstacles are named {entry.name!r}")
            names.append(entry.name)
    return entries


def add_obstacles(spec: mujoco.MjSpec, obstacles: Sequence[Obstacle]) -> list[str]:
    """Add primitives to ``spec``'s world body as static environment geoms; return their names.

    An unnamed primitive ``i`` is called ``obstacle<i>``. The geoms get the environment's
    collision bits (:data:`sclerp_qp.robot.mjcf.ENVIRONMENT_CONTYPE`), so MuJoCo's own contacts
    see them
    touch the robot.

    Raises:
        InvalidObstacleError: If a name is already a geom of the model.
    """
    taken = {g.name for g in spec.geoms if g.name}
    names = []
    for i, obstacle in enumerate(obstacles):
        name = obstacle.name or f"obstacle{i}"
        if name in taken:
            raise InvalidObstacleError(f"obstacle name {name!r} is already a geom of the model")
        spec.worldbody.add_geom(
            name=name,
            contype=ENVIRONMENT_CONTYPE,
            conaffinity=ENVIRONMENT_CONAFFINITY,
            rgba=list(OBSTACLE_RGBA),
            **obstacle.geom(),
        )
        taken.add(name)
        names.append(name)
    return names
