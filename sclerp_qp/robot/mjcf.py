"""MJCF helpers: numbers and comments for generated files, collision bits, joint-limit numerics,
and compiling a spec (a kinematics-only model given a tiny inertia).

Joint speed and acceleration limits travel in an MJCF as ``<numeric>`` entries named by
:data:`VELOCITY_LIMIT_PREFIX` / :data:`ACCELERATION_LIMIT_PREFIX` and the joint, which
:meth:`sclerp_qp.Robot.to_mjcf` writes and :meth:`sclerp_qp.Robot.from_mjcf` reads.
"""

from __future__ import annotations

import textwrap
import warnings
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from ..errors import InvalidRobotError

MASSLESS_MASS, MASSLESS_INERTIA = 1e-6, 1e-12
"""Mass (kg) and inertia (kg m²) given to the bodies of a kinematics-only model (no inertials),
which MuJoCo's compiler would refuse; kinematics do not depend on them."""

VELOCITY_LIMIT_PREFIX = "velocity_limit/"
"""Joint speed limits travel in the MJCF as ``<numeric name="velocity_limit/<joint>">``."""

ACCELERATION_LIMIT_PREFIX = "acceleration_limit/"
"""Joint acceleration limits travel in the MJCF as
``<numeric name="acceleration_limit/<joint>">``."""

ROBOT_CONTYPE, ROBOT_CONAFFINITY = 2, 1
"""Collision bits of robot geoms: they touch environment geoms but not each other."""

ENVIRONMENT_CONTYPE, ENVIRONMENT_CONAFFINITY = 1, 2
"""Collision bits of static scene geoms (doors, obstacles): they touch robot geoms only."""


def mjcf_numbers(values: ArrayLike) -> str:
    """Numbers for an MJCF attribute, space separated, each the shortest decimal within one unit
    in the last place (``0.19135``, not ``0.19134999999999996``; 2π keeps every digit).
    Magnitudes below 1e-15 are written as ``0``."""
    out = []
    for x in np.atleast_1d(np.asarray(values, dtype=float)):
        x = 0.0 if abs(x) < 1e-15 else float(x)
        tol = float(np.spacing(abs(x)))
        for digits in range(1, 18):
            text = f"{x:.{digits}g}"
            if abs(float(text) - x) <= tol:
                break
        out.append(text)
    return " ".join(out)


def mjcf_comment(text: str, indent: int = 2) -> ET.Comment:
    """An XML comment holding ``text`` wrapped to 100 columns."""
    pad = " " * (indent + 2)
    body = textwrap.fill(text, width=100, initial_indent=pad, subsequent_indent=pad)
    return ET.Comment("\n" + body + "\n" + " " * indent)


def compile_spec(spec: mujoco.MjSpec) -> tuple[mujoco.MjModel, bool]:
    """The compiled model, and whether massless bodies had to be given a small inertia."""
    try:
        return spec.compile(), False
    except ValueError as exc:
        if "mass and inertia" not in str(exc):
            raise InvalidRobotError(f"MuJoCo cannot compile the model: {exc}") from exc
    spec.compiler.boundmass = max(spec.compiler.boundmass, MASSLESS_MASS)
    spec.compiler.boundinertia = max(spec.compiler.boundinertia, MASSLESS_INERTIA)
    warnings.warn(
        f"the model has moving bodies without mass or inertia (kinematics only); they are given "
        f"{MASSLESS_MASS:g} kg and {MASSLESS_INERTIA:g} kg m^2 (compiler boundmass and "
        "boundinertia), which does not change the kinematics",
        stacklevel=4,
    )
    try:
        return spec.compile(), True
    except ValueError as exc:
        raise InvalidRobotError(f"MuJoCo cannot compile the model: {exc}") from exc
