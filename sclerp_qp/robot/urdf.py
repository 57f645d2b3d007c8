"""URDF joint speeds: MuJoCo's URDF import drops ``<limit velocity=...>``; they are copied into
the ``velocity_limit/<joint>`` numerics a Robot reads (:mod:`.mjcf`)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import mujoco

from ..errors import InvalidRobotError
from .mjcf import VELOCITY_LIMIT_PREFIX


def add_urdf_velocity_limits(spec: mujoco.MjSpec, text: str, label: str) -> None:
    """Copy a URDF's ``<limit velocity=...>`` into ``velocity_limit/<joint>`` numerics.

    MuJoCo's URDF import drops joint speeds; a zero or missing speed (URDF's "unspecified") is
    skipped, as is a joint that already has a numeric; a negative or non-finite one is
    refused. Text whose root is not ``<robot>`` (MJCF)
    is left alone.

    Args:
        spec: The spec MuJoCo parsed from ``text``.
        text: The model text.
        label: What the error messages call the model (its path, or "the URDF text").
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        if "<robot" not in text:  # MJCF that MuJoCo's parser takes and ElementTree does not
            return
        raise InvalidRobotError(f"{label} is not valid XML: {exc}") from exc
    if root.tag != "robot":
        return
    present = {n.name for n in spec.numerics}
    for joint in root.iter("joint"):
        limit, name = joint.find("limit"), joint.get("name")
        if limit is None or not name or spec.joint(name) is None:
            continue
        try:
            speed = float(limit.get("velocity", "0"))
        except ValueError as exc:
            raise InvalidRobotError(
                f"{label}: joint {name!r} has a non-numeric velocity limit"
            ) from exc
        if not (math.isfinite(speed) and speed >= 0.0):
            raise InvalidRobotError(
                f"{label}: joint {name!r} has velocity limit {limit.get('velocity')!r}; a speed "
                "must be a positive number (0, URDF's 'unspecified', takes the default)"
            )
        if speed > 0.0 and VELOCITY_LIMIT_PREFIX + name not in present:
            spec.add_numeric(name=VELOCITY_LIMIT_PREFIX + name, data=[speed])
