"""The robot's joints in a MuJoCo model: which they are, their ranges and their limits.

A robot's joints are the hinge (``revolute``) and slide (``prismatic``) joints on the chain from
the world to the end-effector site, or the ones named. Their position limits are the MJCF ranges
(a hinge without one gets :data:`UNLIMITED_HINGE_RANGE`); speed and acceleration limits come from
``<numeric>`` entries (:mod:`.mjcf`), else the defaults by joint type.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from ..errors import AssumedLimitsWarning, InvalidRobotError, UnknownChoiceError
from .mjcf import ACCELERATION_LIMIT_PREFIX, VELOCITY_LIMIT_PREFIX

JOINT_TYPES = ("revolute", "prismatic")
"""The joint types of a serial chain: a MuJoCo hinge or slide joint."""
DEFAULT_VELOCITY_LIMITS = {"revolute": math.pi, "prismatic": 0.5}
"""Joint speed limit (rad/s, m/s) used when a model gives none."""

UNLIMITED_HINGE_RANGE = 2.0 * math.pi
"""An MJCF hinge without a range is given [-2π, 2π] rad (one full turn either way; written as
±360 in a file whose ``<compiler angle>`` is degree, MuJoCo's default), written into the model so
that mink sees the same limits. A slide joint without a range is refused."""

MAX_LIMIT = 1e4
"""Largest |joint limit| (rad or m) accepted: wider limits are not a joint's, and their
differences overflow."""

DEFAULT_ACCELERATION_LIMITS = {"revolute": 2.0 * math.pi, "prismatic": 1.0}
"""Joint acceleration limit (rad/s², m/s²) used when a model gives none: the default speed
(:data:`DEFAULT_VELOCITY_LIMITS`) is reached from rest in 0.5 s."""

MJ_JOINT_TYPES = {
    int(mujoco.mjtJoint.mjJNT_HINGE): "revolute",
    int(mujoco.mjtJoint.mjJNT_SLIDE): "prismatic",
}
"""The joint type of each MuJoCo joint type a robot may have."""


def check_ranges(spec: mujoco.MjSpec, model: mujoco.MjModel, joint_ids: list[int]) -> None:
    """Refuse a range with lower > upper (MuJoCo leaves it unlimited) or beyond :data:`MAX_LIMIT`;
    warn when hinge ranges look like radians in a file whose angles are degrees."""
    degree_like = []
    for j in joint_ids:
        name = model.joint(j).name
        lo, hi = (float(x) for x in spec.joint(name).range)
        limited = spec.joint(name).limited
        given = limited == mujoco.mjtLimited.mjLIMITED_TRUE or (
            limited == mujoco.mjtLimited.mjLIMITED_AUTO and (lo, hi) != (0.0, 0.0)
        )
        if given and lo > hi:
            raise InvalidRobotError(
                f'joint {name!r}: range="{lo:g} {hi:g}" has lower > upper; give "lower upper"'
            )
        lower, upper = model.jnt_range[j]
        if model.jnt_limited[j] and max(abs(lower), abs(upper)) > MAX_LIMIT:
            raise InvalidRobotError(
                f"joint {name!r}: limits [{lower:g}, {upper:g}] exceed +-{MAX_LIMIT:g} (rad or m)"
            )
        hinge = model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
        if hinge and model.jnt_limited[j] and 0.0 < max(abs(lo), abs(hi)) <= 2.0 * math.pi:
            degree_like.append(f"{name} [{lo:g}, {hi:g}]")
    if (
        spec.compiler.degree
        and degree_like
        and len(degree_like)
        == sum(
            model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE and model.jnt_limited[j]
            for j in joint_ids
        )
    ):
        warnings.warn(
            "every hinge range is within +-2 pi although the model's angles are degrees "
            f"(MuJoCo's default): {', '.join(degree_like)} read as degrees; add "
            '<compiler angle="radian"/> if they are radians',
            stacklevel=4,
        )


def limit_unlimited_hinges(
    spec: mujoco.MjSpec, model: mujoco.MjModel, joint_ids: Sequence[int]
) -> bool:
    """Give every robot hinge without a range ±:data:`UNLIMITED_HINGE_RANGE` in ``spec``.

    The range is written in the model's own angle unit (±360 where ``<compiler angle>`` is
    degree). Returns whether ``spec`` changed (it must then be compiled again).

    Raises:
        InvalidRobotError: A slide joint without a range (no default length exists).
    """
    unlimited = [j for j in joint_ids if not model.jnt_limited[j]]
    full_turn = 360.0 if spec.compiler.degree else UNLIMITED_HINGE_RANGE
    for j in unlimited:
        name = model.joint(j).name
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
            raise InvalidRobotError(
                f'slide joint {name!r} has no range; give it range="lower upper" (m)'
            )
        spec.joint(name).range = [-full_turn, full_turn]
        spec.joint(name).limited = mujoco.mjtLimited.mjLIMITED_TRUE
    return bool(unlimited)


def robot_joints(
    model: mujoco.MjModel, site_id: int, ee_site: str, joints: Sequence[str] | None
) -> list[int]:
    """Ids of the robot's joints: ``joints`` checked, or the hinge/slide chain to the site."""
    chain: list[int] = []
    body = int(model.site_bodyid[site_id])
    while body != 0:
        start, count = model.body_jntadr[body], model.body_jntnum[body]
        chain[:0] = range(start, start + count) if start >= 0 else []
        body = int(model.body_parentid[body])
    movable = [j for j in chain if int(model.jnt_type[j]) in MJ_JOINT_TYPES]
    if joints is None:
        if not movable:
            raise InvalidRobotError(f"site {ee_site!r} is not moved by any hinge or slide joint")
        return movable

    joints = list(joints)
    if not joints:
        raise InvalidRobotError("joints must name at least one joint")
    if len(set(joints)) != len(joints):
        raise InvalidRobotError(f"joints has duplicates: {joints}")
    all_names = [
        model.joint(j).name for j in range(model.njnt) if int(model.jnt_type[j]) in MJ_JOINT_TYPES
    ]
    ids = []
    for name in joints:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0 or int(model.jnt_type[j]) not in MJ_JOINT_TYPES:
            raise UnknownChoiceError("hinge or slide joint", name, all_names)
        if j not in movable:
            raise InvalidRobotError(f"joint {name!r} does not move site {ee_site!r}")
        ids.append(j)
    return ids


def numeric_limits(
    model: mujoco.MjModel,
    names: tuple[str, ...],
    types: tuple[str, ...],
    prefix: str,
    defaults: dict[str, float],
) -> NDArray[np.float64]:
    """Per-joint limits from ``<numeric name="<prefix><joint>">`` entries, else ``defaults``."""
    limits = np.array([defaults[k] for k in types])
    for i, name in enumerate(names):
        k = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, prefix + name)
        if k < 0:
            continue
        value = model.numeric_data[model.numeric_adr[k]]
        if not (np.isfinite(value) and value > 0.0 and model.numeric_size[k] == 1):
            raise InvalidRobotError(f"numeric {prefix + name!r} must hold one positive number")
        limits[i] = value
    return limits


HOME_KEYFRAME = "home"
"""A model keyframe of this name (as Menagerie models have) is the robot's home configuration."""


class AssumedLimits(NamedTuple):
    """The robot joints whose model gives no speed or no acceleration limit (the defaults,
    :data:`DEFAULT_VELOCITY_LIMITS` and :data:`DEFAULT_ACCELERATION_LIMITS`, stand in).

    Attributes:
        velocity: Joints without a ``velocity_limit/<joint>`` numeric (or URDF speed).
        acceleration: Joints without an ``acceleration_limit/<joint>`` numeric.
    """

    velocity: tuple[str, ...] = ()
    acceleration: tuple[str, ...] = ()

    def sentence(self) -> str:
        """What was assumed, for a warning; empty when nothing was."""
        parts = []
        for kind, names, defaults, units in (
            ("speed", self.velocity, DEFAULT_VELOCITY_LIMITS, ("rad/s", "m/s")),
            ("acceleration", self.acceleration, DEFAULT_ACCELERATION_LIMITS, ("rad/s²", "m/s²")),
        ):
            if names:
                parts.append(
                    f"no {kind} limit for {', '.join(names)}: {defaults['revolute']:.4g} "
                    f"{units[0]} (hinge) or {defaults['prismatic']:g} {units[1]} (slide) assumed"
                )
        return "; ".join(parts)


def assumed_limits(model: mujoco.MjModel, names: Sequence[str]) -> AssumedLimits:
    """Which of ``names`` have no speed and which no acceleration numeric in ``model``."""

    def missing(prefix: str) -> tuple[str, ...]:
        numeric = mujoco.mjtObj.mjOBJ_NUMERIC
        return tuple(n for n in names if mujoco.mj_name2id(model, numeric, prefix + n) < 0)

    return AssumedLimits(missing(VELOCITY_LIMIT_PREFIX), missing(ACCELERATION_LIMIT_PREFIX))


def warn_assumed(assumed: AssumedLimits, label: str) -> None:
    """Warn (an :class:`~sclerp_qp.errors.AssumedLimitsWarning`) when limits were assumed."""
    sentence = assumed.sentence()
    if sentence:
        warnings.warn(
            f'{label}: {sentence}; give <numeric name="velocity_limit/JOINT"> (and '
            "acceleration_limit/JOINT) entries to set them (robot.assumed_limits lists them)",
            AssumedLimitsWarning,
            stacklevel=4,
        )


def home_configuration(
    model: mujoco.MjModel, qpos_adr: NDArray, lower: NDArray, upper: NDArray
) -> NDArray[np.float64]:
    """The robot joints' values in the model's :data:`HOME_KEYFRAME` keyframe when it has one
    inside the limits, else in ``model.qpos0``."""
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, HOME_KEYFRAME)
    if key >= 0:
        q = model.key_qpos[key][qpos_adr].astype(float)
        if np.all(q >= lower) and np.all(q <= upper):
            return q
    return model.qpos0[qpos_adr].astype(float)
