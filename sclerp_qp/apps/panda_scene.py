"""``scenes/panda_capsules.xml``: the Franka Panda's kinematics with jrl's collision capsules.

The arm of the TORM problems (:mod:`sclerp_qp.apps.torm`): MuJoCo Menagerie's Panda
(``franka_emika_panda/panda.xml``) body by body — the same body frames, joint axes and ranges, the
``hand`` body at ``link7`` + 0.107 m along z turned by -45° about z — without meshes, fingers or
actuators, and with one capsule a link from jrl's ``urdfs/panda/capsules/<link>.txt`` (in the
link's own frame, which is the URDF's ``panda_<link>`` frame: the Menagerie bodies are placed as
the URDF's joints). The site ``ee`` is the ``hand`` body's frame, CppFlow's ``panda_hand``.

Self-collision pairs: jrl checks every pair of links except neighbours, ``hand``-``link7``,
``link5``-``link7`` and its list of pairs that never collide inside the limits
(:data:`IGNORED_PAIRS`); those are ``<contact><exclude>`` elements here, so a collision check
that honours MuJoCo's exclusions sees jrl's pairs. ``link0`` (the base) is fixed: to a planner it
is a static geom of the scene (``obstacles=("link0_capsule", ...)``).

Numbers: Menagerie's (Apache-2.0) kinematics, jrl's (MIT) capsules; where they come from and at
which commit: ``scenes/torm/NOTICE``. Joint speed and acceleration limits are Franka's
(:data:`sclerp_qp.robot.bundled.PANDA_VELOCITY_LIMITS`, ``PANDA_ACCELERATION_LIMITS``).
"""

from __future__ import annotations

import csv
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import NamedTuple

from ..robot.bundled import PANDA_ACCELERATION_LIMITS, PANDA_VELOCITY_LIMITS
from ..robot.mjcf import (
    ACCELERATION_LIMIT_PREFIX,
    ROBOT_CONAFFINITY,
    ROBOT_CONTYPE,
    VELOCITY_LIMIT_PREFIX,
    mjcf_comment,
    mjcf_numbers,
)

SCENE_FILE = "panda_capsules.xml"

EE_SITE = "ee"
"""The end-effector site, as on every bundled arm: the Menagerie ``hand`` body's frame
(CppFlow's ``panda_hand``)."""

CAPSULES_FILE = Path("torm") / "panda_capsules.csv"
"""jrl's capsules, relative to ``scenes/``: ``link,x1,y1,z1,x2,y2,z2,radius`` in the link frame."""


class PandaBody(NamedTuple):
    """One body of Menagerie's Panda: its pose in the parent body and its joint.

    Attributes:
        name: The body name (Menagerie's).
        pos: Position in the parent body (m).
        quat: Orientation in the parent body, ``(w, x, y, z)`` as Menagerie writes it (MuJoCo
            normalises it).
        joint: The hinge about the body's z axis, or None for a fixed body.
        range: The joint's limits (rad).
    """

    name: str
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    joint: str | None = None
    range: tuple[float, float] = (-2.8973, 2.8973)


MENAGERIE_PANDA = (
    PandaBody("link0"),
    PandaBody("link1", pos=(0.0, 0.0, 0.333), joint="joint1"),
    PandaBody("link2", quat=(1.0, -1.0, 0.0, 0.0), joint="joint2", range=(-1.7628, 1.7628)),
    PandaBody("link3", pos=(0.0, -0.316, 0.0), quat=(1.0, 1.0, 0.0, 0.0), joint="joint3"),
    PandaBody(
        "link4",
        pos=(0.0825, 0.0, 0.0),
        quat=(1.0, 1.0, 0.0, 0.0),
        joint="joint4",
        range=(-3.0718, -0.0698),
    ),
    PandaBody("link5", pos=(-0.0825, 0.384, 0.0), quat=(1.0, -1.0, 0.0, 0.0), joint="joint5"),
    PandaBody("link6", quat=(1.0, 1.0, 0.0, 0.0), joint="joint6", range=(-0.0175, 3.7525)),
    PandaBody("link7", pos=(0.088, 0.0, 0.0), quat=(1.0, 1.0, 0.0, 0.0), joint="joint7"),
    PandaBody("link8", pos=(0.0, 0.0, 0.107)),
    PandaBody("hand", quat=(0.9238795, 0.0, 0.0, -0.3826834)),
)
"""Menagerie's ``franka_emika_panda/panda.xml`` (commit 1b428b08), base to hand, each body the
child of the one before."""

IGNORED_PAIRS = (
    ("hand", "link7"),
    ("link5", "link7"),
    ("link0", "link2"),
    ("link0", "link3"),
    ("link0", "link4"),
    ("link1", "link3"),
    ("link1", "link4"),
    ("link2", "link4"),
    ("link3", "link5"),
    ("link3", "link6"),
    ("link3", "link7"),
    ("link4", "link6"),
    ("link4", "link7"),
)
"""jrl's Panda pairs left out of its self-collision check beyond neighbouring links
(``ignored_collision_pairs`` and ``PANDA_NEVER_COLLIDING_LINKS`` of ``jrl/robots.py``)."""


def load_capsules(scenes: Path) -> dict[str, tuple[float, ...]]:
    """jrl's capsules from ``scenes/`` :data:`CAPSULES_FILE`: link -> ``(x1, y1, z1, x2, y2, z2,
    radius)`` in the link frame (m)."""
    with open(scenes / CAPSULES_FILE, newline="") as f:
        return {
            row["link"]: tuple(float(row[k]) for k in list(row)[1:]) for row in csv.DictReader(f)
        }


def panda_capsules_mjcf(scenes: Path) -> str:
    """The text of ``scenes/panda_capsules.xml`` (module docstring), capsules read from
    ``scenes``."""
    capsules = load_capsules(scenes)
    root = ET.Element("mujoco", model="panda_capsules")
    root.append(
        mjcf_comment(
            "The Franka Panda: MuJoCo Menagerie's franka_emika_panda/panda.xml kinematics"
            " (Apache-2.0) with jrl's collision capsules (MIT), see scenes/torm/NOTICE. Load it"
            ' with Robot.from_mjcf("scenes/panda_capsules.xml", ee_site="ee"); the site ee is'
            " the hand body's frame. Generated by"
            " python -m sclerp_qp.apps.scenes from sclerp_qp/apps/panda_scene.py and"
            " scenes/torm/panda_capsules.csv; do not edit."
        )
    )
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(root, "option", gravity="0 0 0")
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "joint", axis="0 0 1")
    ET.SubElement(
        default,
        "geom",
        type="capsule",
        contype=str(ROBOT_CONTYPE),
        conaffinity=str(ROBOT_CONAFFINITY),
        density="1000",
        rgba="0.9 0.9 0.92 1",
    )
    custom = ET.SubElement(root, "custom")
    joints = [b.joint for b in MENAGERIE_PANDA if b.joint is not None]
    for prefix, values in (
        (VELOCITY_LIMIT_PREFIX, PANDA_VELOCITY_LIMITS),
        (ACCELERATION_LIMIT_PREFIX, PANDA_ACCELERATION_LIMITS),
    ):
        for name, value in zip(joints, values, strict=True):
            ET.SubElement(custom, "numeric", name=prefix + name, data=mjcf_numbers(value))
    parent = ET.SubElement(root, "worldbody")
    ET.SubElement(parent, "light", name="sun", pos="0 0 3", dir="0 0 -1", directional="true")
    for body in MENAGERIE_PANDA:
        attrs = {"name": body.name}
        if any(body.pos):
            attrs["pos"] = mjcf_numbers(body.pos)
        if body.quat != (1.0, 0.0, 0.0, 0.0):
            attrs["quat"] = mjcf_numbers(body.quat)
        parent = ET.SubElement(parent, "body", attrs)
        if body.joint is not None:
            ET.SubElement(parent, "joint", name=body.joint, range=mjcf_numbers(body.range))
        if body.name in capsules:
            *ends, radius = capsules[body.name]
            ET.SubElement(
                parent,
                "geom",
                name=f"{body.name}_capsule",
                fromto=mjcf_numbers(ends),
                size=mjcf_numbers(radius),
            )
    ET.SubElement(parent, "site", name=EE_SITE, size="0.01", rgba="1 0.8 0 1")
    contact = ET.SubElement(root, "contact")
    for a, b in IGNORED_PAIRS:
        ET.SubElement(contact, "exclude", body1=a, body2=b)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"
