"""Denavit–Hartenberg parameters to the screw description of a serial arm.

A DH table describes an arm by one row ``(a, alpha, d, theta)`` per joint. Two conventions are in
use, and they differ in where a row's frame sits:

- ``"standard"`` (Denavit and Hartenberg; Spong): ``T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(a_i)
  Rx(alpha_i)``. Joint i turns about (or slides along) the z axis of frame i-1.
- ``"modified"`` (Craig; Franka's and many manufacturers' tables): ``T_{i-1,i} = Rx(alpha_{i-1})
  Tx(a_{i-1}) Rz(theta_i) Tz(d_i)``. Row i holds ``a_{i-1}, alpha_{i-1}, d_i, theta_i`` and joint
  i turns about the z axis of frame i.

``theta`` is the offset of a revolute joint (its angle at q = 0) and ``d`` the offset of a
prismatic one. The screw description (Lynch & Park, product of exponentials) of the same arm is,
for each joint, the unit axis ω_i and a point q_i on it, both in the base frame at q = 0, and the
home pose ``M = T_{0,n}(0) · T_tool``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import as_array, as_transform
from ..errors import InvalidRobotError, UnknownChoiceError
from .joints import JOINT_TYPES

CONVENTIONS = ("standard", "modified")
"""The DH conventions :func:`dh_to_screws` understands."""


class DHRow(NamedTuple):
    """One row of a DH table (metres, radians).

    In the ``"modified"`` convention ``a`` and ``alpha`` are those of the previous link
    (``a_{i-1}``, ``alpha_{i-1}``), as printed in Craig-style tables.
    """

    a: float
    alpha: float
    d: float
    theta: float = 0.0


class ScrewChain(NamedTuple):
    """The screw description of a serial arm, the input of :meth:`Robot.from_screws`.

    Attributes:
        axes: (n, 3) unit joint axes ω_i in the base frame at q = 0.
        points: (n, 3) a point q_i on each joint axis, base frame, q = 0.
        home: 4x4 home pose ``T_world_ee`` at q = 0 (gst0, M).
        joint_types: ``"revolute"`` or ``"prismatic"`` per joint.
    """

    axes: NDArray[np.float64]
    points: NDArray[np.float64]
    home: NDArray[np.float64]
    joint_types: tuple[str, ...]


def _rot_x(angle: float) -> NDArray:
    c, s = np.cos(angle), np.sin(angle)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def _rot_z(angle: float) -> NDArray:
    c, s = np.cos(angle), np.sin(angle)
    T = np.eye(4)
    T[0:2, 0:2] = [[c, -s], [s, c]]
    return T


def _translate(x: float = 0.0, z: float = 0.0) -> NDArray:
    T = np.eye(4)
    T[0, 3] = x
    T[2, 3] = z
    return T


def dh_transform(row: DHRow | Sequence[float], convention: str = "standard") -> NDArray:
    """The link transform ``T_{i-1,i}`` of one DH row at its zero joint value.

    Args:
        row: ``(a, alpha, d, theta)``.
        convention: ``"standard"`` or ``"modified"``.

    Returns:
        The 4x4 transform from frame i-1 to frame i.
    """
    a, alpha, d, theta = (float(v) for v in row)
    if convention == "standard":
        return _rot_z(theta) @ _translate(z=d) @ _translate(x=a) @ _rot_x(alpha)
    if convention == "modified":
        return _rot_x(alpha) @ _translate(x=a) @ _rot_z(theta) @ _translate(z=d)
    raise UnknownChoiceError("DH convention", convention, CONVENTIONS)


def dh_to_screws(
    rows: Sequence[DHRow | Sequence[float]] | ArrayLike,
    convention: str = "standard",
    joint_types: Sequence[str] | None = None,
    tool: ArrayLike | None = None,
) -> ScrewChain:
    """Convert a DH table to joint axes, points on the axes and the home pose.

    Walks the chain at q = 0. In the standard convention joint i's axis is the z axis of frame
    i-1 and its point that frame's origin; in the modified convention both come from frame i.

    Args:
        rows: (n, 4) DH rows ``(a, alpha, d, theta)``.
        convention: ``"standard"`` or ``"modified"``.
        joint_types: ``"revolute"`` / ``"prismatic"`` per joint (default: all revolute).
        tool: 4x4 fixed transform from the last DH frame to the end effector (default: identity),
            e.g. a flange offset.

    Returns:
        The :class:`ScrewChain` of the arm.

    Raises:
        InvalidInputError: If ``rows`` is not an (n, 4) finite array or ``tool`` is not rigid.
        UnknownChoiceError: For an unknown convention or joint type.
        InvalidRobotError: If ``joint_types`` has a different length than ``rows``.
    """
    if convention not in CONVENTIONS:
        raise UnknownChoiceError("DH convention", convention, CONVENTIONS)
    table = as_array(rows, "rows", (None, 4))
    n = table.shape[0]
    types = ("revolute",) * n if joint_types is None else tuple(joint_types)
    if len(types) != n:
        raise InvalidRobotError(
            f"rows and joint_types have different lengths: {n} rows, {len(types)} joint types"
        )
    for i, kind in enumerate(types):
        if kind not in JOINT_TYPES:
            raise UnknownChoiceError(f"type of joint {i}", kind, JOINT_TYPES)
    T_tool = np.eye(4) if tool is None else as_transform(tool, "tool")

    axes = np.empty((n, 3))
    points = np.empty((n, 3))
    T = np.eye(4)
    for i, row in enumerate(table):
        if convention == "standard":
            T_joint = T
        else:
            T_joint = T @ _rot_x(row[1]) @ _translate(x=row[0])
        axes[i] = T_joint[:3, 2]
        points[i] = T_joint[:3, 3]
        T = T @ dh_transform(row, convention)
    return ScrewChain(axes=axes, points=points, home=T @ T_tool, joint_types=types)
