"""The seed's screw description of an arm as MJCF: what :meth:`sclerp_qp.Robot.from_screws` builds.

Forward kinematics of the generated model are the product of exponentials
``T_world_ee(q) = exp([S_1] q_1) ... exp([S_n] q_n) · M`` (Lynch & Park), with
``S_i = (-ω_i × q_i, ω_i)`` for a revolute joint and ``S_i = (ω_i, 0)`` for a prismatic one: one
nested body per joint, every body frame at the world origin with identity orientation, joint i
placed at q_i along ω_i, and the end-effector site :data:`EE_SITE` at ``M`` in the last body.

A joint whose lower and upper limits are equal is *locked* at that value: its body is placed at
``exp([S_i] v)`` (the factor it contributes at its value v), its MuJoCo joint stays in the model
without a range, and it is no joint of the robot (as a scene's door hinge is not): the robot's
``n`` and ``q`` count the other joints. (MuJoCo cannot hold an equal range: it would leave the
joint unlimited, and the robot would move it.)
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import as_array, as_transform, as_vector, check_positive, shown
from ..errors import InvalidInputError, InvalidRobotError, UnknownChoiceError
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

MAX_LINK_RADIUS = 1.0
"""The thickest link (m) :meth:`Robot.from_screws` draws: no arm's links are thicker."""

MAX_EXTENT = 1e6
"""The largest coordinate (m) of a joint point or of the home pose: beyond it the links' masses
and inertias overflow MuJoCo's arithmetic."""

RATE_RANGE = (1e-6, 1e6)
"""Speed (rad/s or m/s) and acceleration (rad/s² or m/s²) limits must lie in this range: below,
MuJoCo's numbers round them to zero; above, the timing's arithmetic overflows."""


class ChainMJCF(NamedTuple):
    """The generated model and which of its joints the robot moves.

    Attributes:
        xml: The MJCF text.
        joints: The robot's joints: every joint but the locked ones (lower == upper).
    """

    xml: str
    joints: tuple[str, ...]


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
) -> ChainMJCF:
    """The MJCF of a screw chain and its moving joints, every input checked first.

    Arguments and errors are those of :meth:`sclerp_qp.Robot.from_screws`.
    """
    radius = _link_radius(link_radius)
    if not isinstance(model_name, str) or not model_name:
        raise InvalidRobotError(f"model_name must be a non-empty string, got {shown(model_name)}")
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
    for what, values in (("points", anchors), ("home's position", M[:3, 3])):
        if np.abs(values).max() > MAX_EXTENT:
            raise InvalidRobotError(
                f"{what} must lie within {MAX_EXTENT:g} m of the origin, got "
                f"{np.abs(values).max():.3g} m"
            )
    lo = as_vector(lower, n, "lower")
    hi = as_vector(upper, n, "upper")
    for name, a, b in zip(names, lo, hi, strict=True):
        if a > b:
            raise InvalidRobotError(f"joint {name!r}: lower limit {a:g} > upper limit {b:g}")
        if max(abs(a), abs(b)) > MAX_LIMIT:
            raise InvalidRobotError(
                f"joint {name!r}: limits [{a:g}, {b:g}] exceed +-{MAX_LIMIT:g} (rad or m)"
            )
    speeds = _rates(velocity_limits, "velocity_limits", names, types, DEFAULT_VELOCITY_LIMITS)
    accels = _rates(
        acceleration_limits, "acceleration_limits", names, types, DEFAULT_ACCELERATION_LIMITS
    )
    moving = tuple(name for name, a, b in zip(names, lo, hi, strict=True) if a < b)
    if not moving:
        raise InvalidRobotError(
            "every joint is locked (lower == upper): a robot needs at least one joint that moves"
        )
    xml = _chain_xml(model_name, names, types, omegas, anchors, M, lo, hi, speeds, accels, radius)
    return ChainMJCF(xml, moving)


def _link_radius(value: object) -> float:
    try:
        radius = check_positive(value, "link_radius", " (m)")
    except InvalidInputError as exc:
        raise InvalidRobotError(str(exc)) from None
    if radius > MAX_LINK_RADIUS:
        raise InvalidRobotError(
            f"link_radius must be at most {MAX_LINK_RADIUS:g} m, got {radius:g}"
        )
    return radius


def _rates(
    values: ArrayLike | None,
    key: str,
    names: tuple[str, ...],
    types: tuple[str, ...],
    defaults: dict[str, float],
) -> NDArray:
    """Per-joint speed or acceleration limits, each in :data:`RATE_RANGE` (or the defaults)."""
    if values is None:
        return np.array([defaults[k] for k in types])
    rates = as_vector(values, len(names), key)
    low, high = RATE_RANGE
    for i, (name, r) in enumerate(zip(names, rates, strict=True)):
        if not low <= r <= high:
            raise InvalidRobotError(
                f"{key}[{i}] (joint {name!r}) must be a positive number in [{low:g}, {high:g}], "
                f"got {r:g}"
            )
    return rates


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
        body = {"name": f"{name}_link"}
        joint = {"name": name, "axis": mjcf_numbers(axes[i])}
        if lower[i] < upper[i]:
            joint["range"] = mjcf_numbers([lower[i], upper[i]])
        else:  # locked: the body at the joint's fixed factor, the joint no robot joint
            body.update(_locked_frame(types[i], axes[i], anchors[i], float(lower[i])))
        parent = ET.SubElement(parent, "body", body)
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


def _locked_frame(kind: str, axis: NDArray, anchor: NDArray, value: float) -> dict[str, str]:
    """The body frame ``exp([S] value)`` of a locked joint (relative to its parent, whose frame
    is the world's at q = 0): a turn about the axis through ``anchor``, or a slide along it."""
    if kind == "prismatic":
        return {"pos": mjcf_numbers(value * axis)}
    quat = np.array([np.cos(value / 2.0), *(np.sin(value / 2.0) * axis)])
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, quat)
    pos = anchor - R.reshape(3, 3) @ anchor
    return {"pos": mjcf_numbers(pos), "quat": mjcf_numbers(quat)}
