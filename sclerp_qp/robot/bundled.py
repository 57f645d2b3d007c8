"""Bundled arms: nothing to download, every number stated with its source.

Each factory returns a fresh :class:`~sclerp_qp.Robot` with the end-effector site ``"ee"``.

Example:
    >>> from sclerp_qp import robots
    >>> arm = robots.get("baxter")
    >>> arm.names
    ('s0', 's1', 'e0', 'e1', 'w0', 'w1', 'w2')
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import UnknownChoiceError
from .dh import DHRow, dh_to_screws
from .robot import Robot


class BaxterDimensions(NamedTuple):
    """Link lengths of the seed's Baxter arm (m), named as in the paper.

    ``l7 = sqrt(l5² + l6²)`` is not a separate segment and is left out.
    """

    l1: float
    l2: float
    l3: float
    l4: float
    l5: float
    l6: float
    l8: float

    @property
    def reach(self) -> float:
        """``L = l2 + l3 + l5 + l8``, the horizontal reach at the home pose (m)."""
        return self.l2 + self.l3 + self.l5 + self.l8

    @property
    def wrist_height(self) -> float:
        """``l1 - l4 - l6``, the height of the wrist and end effector at the home pose (m)."""
        return self.l1 - self.l4 - self.l6


BAXTER = BaxterDimensions(
    l1=0.27035, l2=0.069, l3=0.36435, l4=0.069, l5=0.37429, l6=0.010, l8=0.229525
)
"""The seed paper's Baxter lengths in metres."""

BAXTER_NAMES = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
BAXTER_LOWER = (-1.70168, -2.147, -3.05418, -0.05, -3.059, -1.5708, -3.059)
BAXTER_UPPER = (1.70168, 1.047, 3.05418, 2.618, 3.059, 2.094, 3.059)
BAXTER_VELOCITY_LIMITS = (1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0)

UR5E_DH = (
    DHRow(a=0.0, alpha=math.pi / 2, d=0.1625),
    DHRow(a=-0.425, alpha=0.0, d=0.0),
    DHRow(a=-0.3922, alpha=0.0, d=0.0),
    DHRow(a=0.0, alpha=math.pi / 2, d=0.1333),
    DHRow(a=0.0, alpha=-math.pi / 2, d=0.0997),
    DHRow(a=0.0, alpha=0.0, d=0.0996),
)
"""UR5e standard DH table (Universal Robots' published DH parameters), rows (a, alpha, d, theta)."""

PANDA_DH = (
    DHRow(a=0.0, alpha=0.0, d=0.333),
    DHRow(a=0.0, alpha=-math.pi / 2, d=0.0),
    DHRow(a=0.0, alpha=math.pi / 2, d=0.316),
    DHRow(a=0.0825, alpha=math.pi / 2, d=0.0),
    DHRow(a=-0.0825, alpha=-math.pi / 2, d=0.384),
    DHRow(a=0.0, alpha=math.pi / 2, d=0.0),
    DHRow(a=0.088, alpha=math.pi / 2, d=0.0),
)
"""Franka Emika Panda modified (Craig) DH table as Franka publishes it, rows (a_{i-1},
alpha_{i-1}, d_i, theta_i)."""

PANDA_FLANGE = 0.107
"""Distance (m) from Panda frame 7 to the flange along its z axis (Franka's "flange" row)."""


def _rz(angle: float) -> NDArray[np.float64]:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def baxter() -> Robot:
    """The seed paper's 7-DoF Baxter arm (joints s0 s1 e0 e1 w0 w1 w2).

    Kinematics from the seed paper (lengths :data:`BAXTER`), with the axis list rebuilt from the
    arm's physical structure (yaw, then pitch and roll alternating) as tabulated in docs/design.md;
    joint limits and speed limits from Baxter's URDF. Home pose gst0: ``R = Rz(-π/4)``,
    ``p = (L cos π/4, L cos π/4, l1 - l4 - l6) = (0.73339, 0.73339, 0.19135)``; the end
    effector's y axis is the approach axis.
    """
    b = BAXTER
    c = math.cos(math.pi / 4)
    roll, pitch = (c, c, 0.0), (-c, c, 0.0)
    elbow = b.l2 + b.l3
    wrist = elbow + b.l5
    axes = [(0.0, 0.0, 1.0), pitch, roll, pitch, roll, pitch, roll]
    points = [
        (0.0, 0.0, 0.0),
        (b.l2 * c, b.l2 * c, b.l1),
        (0.0, 0.0, b.l1),
        (elbow * c, elbow * c, b.l1 - b.l4),
        (elbow * c, elbow * c, b.l1 - b.l4),
        (wrist * c, wrist * c, b.wrist_height),
        (wrist * c, wrist * c, b.wrist_height),
    ]
    home = np.eye(4)
    home[:3, :3] = _rz(-math.pi / 4)
    home[:3, 3] = (b.reach * c, b.reach * c, b.wrist_height)
    return Robot.from_screws(
        axes,
        points,
        home,
        BAXTER_LOWER,
        BAXTER_UPPER,
        names=BAXTER_NAMES,
        velocity_limits=BAXTER_VELOCITY_LIMITS,
        link_radius=0.035,
        model_name="baxter",
    )


def ur5e() -> Robot:
    """A 6-DoF UR5e-like arm from Universal Robots' published standard DH table.

    Kinematics only (:data:`UR5E_DH`; no meshes, no dynamics). Limits ±2π on every joint and
    speed limits π rad/s (180°/s), both from the UR5e data sheet. The end effector is the tool
    flange (DH frame 6).
    """
    chain = dh_to_screws(UR5E_DH, "standard")
    return Robot.from_screws(
        chain.axes,
        chain.points,
        chain.home,
        [-2 * math.pi] * 6,
        [2 * math.pi] * 6,
        names=("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3"),
        velocity_limits=[math.pi] * 6,
        link_radius=0.045,
        model_name="ur5e",
    )


PANDA_LOWER = (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973)
PANDA_UPPER = (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973)
PANDA_VELOCITY_LIMITS = (2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100)


def panda() -> Robot:
    """A 7-DoF Panda-like arm from Franka's published modified DH table.

    Kinematics only (:data:`PANDA_DH` plus the 0.107 m flange; no hand, no meshes). Joint and
    speed limits from Franka's robot specification. Its home configuration q = 0 lies *outside*
    its own limits: joint 4 must stay in [-3.0718, -0.0698].
    """
    flange = np.eye(4)
    flange[2, 3] = PANDA_FLANGE
    chain = dh_to_screws(PANDA_DH, "modified", tool=flange)
    return Robot.from_screws(
        chain.axes,
        chain.points,
        chain.home,
        PANDA_LOWER,
        PANDA_UPPER,
        names=tuple(f"joint{i}" for i in range(1, 8)),
        velocity_limits=PANDA_VELOCITY_LIMITS,
        link_radius=0.05,
        model_name="panda",
    )


SCARA_LINKS = (0.35, 0.30)
"""Inner and outer arm lengths of the SCARA (m)."""

SCARA_HEIGHT = 0.40
"""Height of the arm plane above the base (m)."""

SCARA_QUILL = 0.20
"""Stroke of the SCARA's quill (m), downwards from the arm plane."""


def scara() -> Robot:
    """A 4-DoF SCARA: shoulder, elbow (revolute, vertical), quill (prismatic, down), wrist.

    Dimensions are illustrative, typical of a 0.65 m-reach SCARA (:data:`SCARA_LINKS`,
    :data:`SCARA_HEIGHT`, :data:`SCARA_QUILL`), not any product. The tool points down
    (``R = Rx(π)``); joint 3 slides along -z by q3 ∈ [0, 0.2] m and the wrist turns about the
    tool axis.
    """
    a1, a2 = SCARA_LINKS
    h = SCARA_HEIGHT
    down = (0.0, 0.0, -1.0)
    axes = [(0.0, 0.0, 1.0), (0.0, 0.0, 1.0), down, down]
    points = [(0.0, 0.0, h), (a1, 0.0, h), (a1 + a2, 0.0, h), (a1 + a2, 0.0, h - 0.10)]
    home = np.diag([1.0, -1.0, -1.0, 1.0])
    home[:3, 3] = (a1 + a2, 0.0, h - 0.15)
    return Robot.from_screws(
        axes,
        points,
        home,
        [-2.5, -2.5, 0.0, -2 * math.pi],
        [2.5, 2.5, SCARA_QUILL, 2 * math.pi],
        joint_types=("revolute", "revolute", "prismatic", "revolute"),
        names=("shoulder", "elbow", "quill", "wrist"),
        velocity_limits=(3.0, 3.0, 1.0, 6.0),
        link_radius=0.04,
        model_name="scara",
    )


BUNDLED: Mapping[str, Callable[[], Robot]] = MappingProxyType(
    {"baxter": baxter, "panda": panda, "scara": scara, "ur5e": ur5e}
)
"""Bundled arm name -> factory."""


def get(name: str) -> Robot:
    """A fresh bundled arm by name.

    Raises:
        UnknownChoiceError: If ``name`` is not in :data:`BUNDLED` (the message lists them).
    """
    if name not in BUNDLED:
        raise UnknownChoiceError("robot", name, BUNDLED)
    return BUNDLED[name]()
