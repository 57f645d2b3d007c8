"""End-effector poses from a CSV file: one pose a row, ``x,y,z,qw,qx,qy,qz``.

Rows are metres and a scalar-first unit quaternion. A first line that is not all numbers is a
header; a row of eight numbers starts with an index (CppFlow's and TORM's paths,
``index,x,y,z,qw,qx,qy,qz``), which is dropped. A quaternion whose norm is within
:data:`QUATERNION_TOLERANCE` of 1 is normalised; any other is refused, naming the row.
"""

from __future__ import annotations

import csv
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidInputError, InvalidQuaternionError

QUATERNION_TOLERANCE = 1e-3
"""A quaternion whose norm is within this of 1 is normalised; any other is refused."""


def pose_from_row(values: ArrayLike, where: str) -> NDArray[np.float64]:
    """The 4x4 pose ``T_world_ee`` of ``x,y,z,qw,qx,qy,qz`` (7 numbers).

    Raises:
        InvalidInputError: Not 7 finite numbers.
        InvalidQuaternionError: A quaternion whose norm is not 1 within
            :data:`QUATERNION_TOLERANCE`.
    """
    v = np.asarray(values, dtype=float)
    if v.shape != (7,) or not np.all(np.isfinite(v)):
        raise InvalidInputError(f"{where} must be 7 finite numbers x,y,z,qw,qx,qy,qz, got {v}")
    quat = v[3:]
    norm = float(np.linalg.norm(quat))
    if abs(norm - 1.0) > QUATERNION_TOLERANCE:
        raise InvalidQuaternionError(
            f"{where}: quaternion (qw, qx, qy, qz) = {tuple(quat.tolist())} has norm {norm:.6g}; "
            f"give a unit quaternion (norm 1 within {QUATERNION_TOLERANCE:g})"
        )
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, quat / norm)
    T = np.eye(4)
    T[:3, :3] = R.reshape(3, 3)
    T[:3, 3] = v[:3]
    return T


def read_poses(path: str | Path) -> NDArray[np.float64]:
    """The poses (N, 4, 4) of a CSV file (module docstring).

    Raises:
        InvalidInputError: A missing or unreadable file, no pose rows, a row of other than 7 (or
            8, with an index) numbers, or a non-numeric row after the header.
        InvalidQuaternionError: A non-unit quaternion (the row is named).
    """
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = [r for r in csv.reader(f) if any(cell.strip() for cell in r)]
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInputError(f"cannot read the poses file {str(path)!r}: {exc}") from None
    poses = []
    for line, row in enumerate(rows, start=1):
        try:
            values = [float(cell) for cell in row]
        except ValueError:
            if line == 1:
                continue  # a header
            raise InvalidInputError(
                f"{path.name} line {line}: expected numbers x,y,z,qw,qx,qy,qz, got {row}"
            ) from None
        if len(values) == 8:
            values = values[1:]
        if len(values) != 7:
            raise InvalidInputError(
                f"{path.name} line {line}: expected 7 numbers x,y,z,qw,qx,qy,qz (or 8 with an "
                f"index first), got {len(values)}"
            )
        poses.append(pose_from_row(values, f"{path.name} line {line}"))
    if not poses:
        raise InvalidInputError(f"{path.name} holds no pose rows")
    return np.array(poses)
