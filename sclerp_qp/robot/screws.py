"""The seed's screw description of an arm as MJCF: what :meth:`sclerp_qp.Robot.from_screws` builds.

Forward kinematics of the generated model are the product of exponentials
``T_world_ee(q) = exp([S_1] q_1) ... exp([S_n] q_n) · M`` (Lynch & Park), with
``S_i = (-ω_i × q_i, ω_i)`` for a revolute joint and ``S_i = (ω_i, 0)`` for a prismatic one: one
nested body per joint, every body frame at the world origin with identity orientation, joint i
placed at q_i along ω_i, and the end-effector site :data:`EE_SITE` at ``M`` in the last body.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import as_array, as_transform, as_vector
from ..errors import InvalidRobotError, UnknownChoiceError
from .joints import (
    DEFAULT_ACCELERATION_LIMITS,
    DEFAULT_VELOCITY_LIMITS,
    JOINT_TYPES,
    MAX_LIMIT,
)
from .mjcf import (
    ACCELERATION_LIMIT_PREFIX,
    ROBOT_CONAFFINITY,
    ROBOT_CONTYPE,
    VELOCITY_LIMIT_PREFIX,
    mjcf_comment,
    mjcf_numbers,
)

AXIS_TOLERANCE = 1e-6
"""Largest | |ω| - 1 | accepted for a joint axis. Axes within it are renormalised exactly;
axes outside it are refused rather than silently rescaled (a non-unit screw axis changes what a
joint value means)."""

EE_SITE = "ee"
"""Name of the end-effector site that :meth:`Robot.from_screws` creates."""

LINK_RADIUS = 0.04
"""Default radius (m) of the capsules that :meth:`Robot.from_screws` draws along the chain."""

_MIN_LINK_LENGTH = 1e-6
_LINK_COLORS = ("0.80 0.20 0.15 1", "0.25 0.25 0.28 1")


def screw_chain_mjcf(
    axes: ArrayLike,
    points: Sequence[ArrayLike | None] | ArrayLike,
    home: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    joint_types: Sequence[str] | None = None,
    names: Sequence[str] | None = None,
    velocity_limits: ArrayLike | None = None,
    acceleration_limits: ArrayLike | None = None,
    *,
    link_radius: float = LINK_RADIUS,
    model_name: str = "arm",
) -> str:
    """The MJCF of a screw chain, every input checked first.

    Arguments and errors are those of :meth:`sclerp_qp.Robot.from_screws`.
    """
    for key, value in (("names", names), ("joint_types", joint_types)):
        if isinstance(value, str):
            raise InvalidRobotError(f"{key} must be a list of strings, got the string {value!r}")
    n = _chain_length(
        axes=axes,
        points=points,
        lower=lower,
        upper=upper,
        joint_types=joint_types,
        names=names,
        velocity_limits=velocity_limits,
        acceleration_limits=acceleration_limits,
    )
    names = tuple(f"j{i}" for i in range(n)) if names is None else tuple(names)
    if len(set(names)) != n or not all(isinstance(s, str) and s for s in names):
        raise InvalidRobotError(f"joint names must be distinct non-empty strings, got {names}")
    types = ("revolute",) * n if joint_types is None else tuple(joint_types)
    for name, kind in zip(names, types, strict=True):
        if kind not in JOINT_TYPES:
            raise UnknownChoiceError(f"type of joint {name!r}", kind, JOINT_TYPES)
    omegas = _unit_axes(as_array(axes, "axes", (n, 3)), names)
    anchors = _anchors(points, types, names)
    M = as_transform(home, "home")
    lo = as_vector(lower, n, "lower")
    hi = as_vector(upper, n, "upper")
    for name, a, b in zip(names, lo, hi, strict=True):
        if a > b:
            raise InvalidRobotError(f"joint {name!r}: lower limit {a:g} > upper limit {b:g}")
        if max(abs(a), abs(b)) > MAX_LIMIT:
            raise InvalidRobotError(
                f"joint {name!r}: limits [{a:g}, {b:g}] exceed +-{MAX_LIMIT:g} (rad or m)"
            )
    if velocity_limits is None:
        speeds = np.array([DEFAULT_VELOCITY_LIMITS[k] for k in types])
    else:
        speeds = as_vector(velocity_limits, n, "velocity_limits")
    for name, s in zip(names, speeds, strict=True):
        if s <= 0.0:
            raise InvalidRobotError(f"joint {name!r}: velocity limit {s:g} must be positive")
    if acceleration_limits is None:
        accels = np.array([DEFAULT_ACCELERATION_LIMITS[k] for k in types])
    else:
        accels = as_vector(acceleration_limits, n, "acceleration_limits")
    for name, a in zip(names, accels, strict=True):
        if a <= 0.0:
            raise InvalidRobotError(f"joint {name!r}: acceleration limit {a:g} must be positive")
    if not link_radius > 0.0:
        raise InvalidRobotError(f"link_radius must be positive, got {link_radius}")

    return _chain_xml(
        model_name, names, types, omegas, anchors, M, lo, hi, speeds, accels, link_radius
    )


def _chain_length(**lists: object) -> int:
    """The common length of the given sequences (None entries skipped), else raise."""
    lengths = {}
    for key, value in lists.items():
        if value is None:
            continue
        try:
            lengths[key] = len(value)  # type: ignore[arg-type]
        except TypeError as exc:
            raise InvalidRobotError(
                f"{key} must be a sequence, got {type(value).__name__}"
            ) from exc
    if len(set(lengths.values())) > 1:
        listed = ", ".join(f"{k} {v}" for k, v in lengths.items())
        raise InvalidRobotError(f"lists of different lengths: {listed}")
    n = lengths["axes"]
    if n == 0:
        raise InvalidRobotError("axes is empty; a robot needs at least one joint")
    return n


def _unit_axes(axes: NDArray, names: tuple[str, ...]) -> NDArray:
    out = np.empty_like(axes)
    for i, (name, w) in enumerate(zip(names, axes, strict=True)):
        norm = float(np.linalg.norm(w))
        if norm < AXIS_TOLERANCE:
            raise InvalidRobotError(f"joint {name!r} has a zero axis {w.tolist()}")
        if abs(norm - 1.0) > AXIS_TOLERANCE:
            raise InvalidRobotError(
                f"joint {name!r} axis {w.tolist()} has norm {norm:.6g}; give a unit vector"
            )
        out[i] = w / norm
    return out


def _anchors(
    points: Sequence[ArrayLike | None] | ArrayLike, types: tuple[str, ...], names: tuple[str, ...]
) -> NDArray:
    """Points on the joint axes; a prismatic joint without one reuses the previous anchor."""
    anchors = np.zeros((len(names), 3))
    previous = np.zeros(3)
    for i, (name, kind) in enumerate(zip(names, types, strict=True)):
        p = points[i]  # type: ignore[index]
        missing = p is None or not np.all(np.isfinite(np.asarray(p, dtype=float)))
        if missing and kind == "revolute":
            raise InvalidRobotError(f"revolute joint {name!r} needs a point on its axis, got {p}")
        anchors[i] = previous if missing else as_array(p, f"points[{i}]", (3,))
        previous = anchors[i]
    return anchors


def _chain_xml(
    model_name: str,
    names: tuple[str, ...],
    types: tuple[str, ...],
    axes: NDArray,
    anchors: NDArray,
    home: NDArray,
    lower: NDArray,
    upper: NDArray,
    speeds: NDArray,
    accels: NDArray,
    radius: float,
) -> str:
    """MJCF whose forward kinematics equal the product of exponentials of the screw chain."""
    root = ET.Element("mujoco", model=model_name)
    root.append(
        mjcf_comment(
            "Generated by sclerp_qp.Robot.from_screws. Every body frame sits at the world origin"
            " with identity orientation, so at q = 0 all frames coincide and body i's pose is"
            " exp([S_1] q_1) ... exp([S_i] q_i); the site 'ee' is the home pose M."
        )
    )
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(root, "option", gravity="0 0 0")
    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "headlight", ambient="0.35 0.35 0.35", diffuse="0.6 0.6 0.6")
    default = ET.SubElement(root, "default")
    link = ET.SubElement(default, "default", {"class": "link"})
    ET.SubElement(
        link,
        "geom",
        type="capsule",
        size=mjcf_numbers(radius),
        contype=str(ROBOT_CONTYPE),
        conaffinity=str(ROBOT_CONAFFINITY),
        density="1000",
    )
    custom = ET.SubElement(root, "custom")
    for name, speed in zip(names, speeds, strict=True):
        ET.SubElement(
            custom, "numeric", name=VELOCITY_LIMIT_PREFIX + name, data=mjcf_numbers(speed)
        )
    for name, accel in zip(names, accels, strict=True):
        ET.SubElement(
            custom, "numeric", name=ACCELERATION_LIMIT_PREFIX + name, data=mjcf_numbers(accel)
        )

    parent = ET.SubElement(root, "worldbody")
    ET.SubElement(parent, "light", name="sun", pos="0 0 3", dir="0 0 -1", directional="true")
    ends = [*anchors[1:], home[:3, 3]]
    for i, name in enumerate(names):
        parent = ET.SubElement(parent, "body", name=f"{name}_link")
        joint = {
            "name": name,
            "axis": mjcf_numbers(axes[i]),
            "range": mjcf_numbers([lower[i], upper[i]]),
        }
        if types[i] == "revolute":
            joint.update(type="hinge", pos=mjcf_numbers(anchors[i]))
        else:
            joint.update(type="slide")
        ET.SubElement(parent, "joint", joint)
        rgba = _LINK_COLORS[i % 2]
        geom = {"name": f"{name}_geom", "class": "link", "rgba": rgba}
        if np.linalg.norm(ends[i] - anchors[i]) > _MIN_LINK_LENGTH:
            geom["fromto"] = mjcf_numbers([*anchors[i], *ends[i]])
        else:
            geom.update(type="sphere", pos=mjcf_numbers(anchors[i]))
        ET.SubElement(parent, "geom", geom)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, home[:3, :3].flatten())
    ET.SubElement(
        parent, "site", name=EE_SITE, pos=mjcf_numbers(home[:3, 3]), quat=mjcf_numbers(quat)
    )
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"
