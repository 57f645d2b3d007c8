"""Values from the command line: goals, obstacles, start configurations, numbers of a kind, and
the planner and timing options, each checked before any work with an error naming the option."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInputError, UnknownChoiceError
from .pose_file import pose_from_row


def _numbers(text: str, what: str) -> NDArray[np.float64]:
    parts = [p for p in text.replace(",", " ").split() if p]
    try:
        values = np.array([float(p) for p in parts])
    except ValueError:
        raise InvalidInputError(f"{what} must be comma-separated numbers, got {text!r}") from None
    if not np.all(np.isfinite(values)):
        raise InvalidInputError(f"{what} contains NaN or inf: {text!r}")
    return values


def parse_goal(text: str, index: int = 1) -> NDArray[np.float64]:
    """A goal ``x,y,z,qw,qx,qy,qz`` (metres; scalar-first quaternion) as a 4x4 pose.

    A quaternion whose norm is within :data:`QUATERNION_TOLERANCE` of 1 is normalised; any other
    is refused (a typo is likelier than a meant scale).

    Raises:
        InvalidInputError: If there are not 7 numbers.
        InvalidQuaternionError: If the quaternion is not unit.
    """
    values = _numbers(text, f"--goal {index}")
    if values.shape != (7,):
        raise InvalidInputError(
            f"--goal {index} must be 7 numbers x,y,z,qw,qx,qy,qz, got {len(values)}: {text!r}"
        )
    return pose_from_row(values, f"--goal {index}")


_OBSTACLE_FORMS = {
    "sphere": ("x,y,z,r", 4),
    "box": ("x,y,z,hx,hy,hz", 6),
    "capsule": ("x0,y0,z0,x1,y1,z1,r", 7),
}


def parse_obstacle(text: str, index: int = 1):
    """An obstacle ``sphere:x,y,z,r``, ``box:x,y,z,hx,hy,hz`` or ``capsule:x0,..,z1,r`` (m).

    Raises:
        UnknownChoiceError: For a kind other than sphere, box, capsule.
        InvalidInputError: For the wrong count of numbers.
        InvalidObstacleError: For a non-positive size.
    """
    from ..robot.obstacles import Box, Capsule, Sphere

    kind, _, numbers = text.partition(":")
    kind = kind.strip().lower()
    if kind not in _OBSTACLE_FORMS:
        raise UnknownChoiceError(f"--obstacle {index} kind", kind, _OBSTACLE_FORMS)
    form, count = _OBSTACLE_FORMS[kind]
    v = _numbers(numbers, f"--obstacle {index}")
    if v.shape != (count,):
        raise InvalidInputError(
            f"--obstacle {index} must be {kind}:{form} ({count} numbers), got {len(v)}: {text!r}"
        )
    name = f"obstacle{index}"
    if kind == "sphere":
        return Sphere(v[:3], v[3], name=name)
    if kind == "box":
        return Box(v[:3], v[3:], name=name)
    return Capsule(v[:3], v[3:6], v[6], name=name)


def parse_start(text: str, n: int) -> NDArray[np.float64]:
    """The start configuration ``q1,q2,...`` (rad or m) of an ``n``-joint robot."""
    q = _numbers(text, "--start")
    if q.shape != (n,):
        raise InvalidInputError(f"--start must have {n} joint values for this robot, got {len(q)}")
    return q


def methods(choice: str) -> tuple[str, ...]:
    """The methods of ``--method``: ``both`` is pinv, then qp."""
    return ("pinv", "qp") if choice == "both" else (choice,)


PLANNER_FLAGS = {
    "max_step": "--max-step",
    "position_tolerance": "--position-tolerance",
    "orientation_tolerance": "--orientation-tolerance",
    "solver": "--solver",
    "repair": "--no-repair",
    "ik_samples": "--ik-samples",
    "seed": "--seed",
    "max_deviation": "--max-deviation",
}
"""The PlanOptions fields the command line sets, and their options."""


def planner_options(args: argparse.Namespace) -> dict[str, object]:
    """The PlanOptions fields given on the command line, validated before any planning."""
    from dataclasses import replace

    from ..planning.options import PlanOptions

    options = {name: getattr(args, name) for name in PLANNER_FLAGS}
    options = {k: v for k, v in options.items() if v is not None}
    try:
        replace(PlanOptions(), **options).validated()
    except InvalidInputError as exc:
        text = str(exc)
        flag = next((PLANNER_FLAGS[n] for n in options if text.startswith(n)), None)
        if flag is None and "solver" in options and "solver" in text:
            flag = "--solver"
        if flag is None:
            raise
        raise InvalidInputError(f"{flag}: {text}") from None
    return options


def checked_margin(margin: float) -> float:
    """``--safety-margin`` validated as ``PlanOptions.safety_margin``, named by its flag."""
    from ..planning.options import PlanOptions

    try:
        PlanOptions(safety_margin=margin).validated()
    except InvalidInputError as exc:
        raise InvalidInputError(f"--safety-margin: {exc}") from None
    return margin


def timing_options(args: argparse.Namespace) -> dict[str, float]:
    """``--dt``, ``--velocity-scale`` and ``--acceleration-scale`` as keywords."""
    return {
        "dt": args.dt,
        "velocity_scale": args.velocity_scale,
        "acceleration_scale": args.acceleration_scale,
    }


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _finite_number(text: str, zero: bool) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and (value > 0.0 or (zero and value == 0.0))):
        wanted = "a number >= 0" if zero else "a positive number"
        raise argparse.ArgumentTypeError(f"must be {wanted}, got {text!r}")
    return value


def non_negative_number(text: str) -> float:
    """An argparse type: a finite number >= 0."""
    return _finite_number(text, zero=True)


def positive_number(text: str) -> float:
    """An argparse type: a finite number > 0."""
    return _finite_number(text, zero=False)


def deviation_bound(text: str) -> tuple[float, float]:
    """An argparse type: ``M,RAD``, two positive numbers (metres, radians)."""
    try:
        values = tuple(float(x) for x in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 2 or not all(math.isfinite(v) and v > 0.0 for v in values):
        raise argparse.ArgumentTypeError(
            f"must be two positive numbers M,RAD (metres, radians), got {text!r}"
        )
    return values  # type: ignore[return-value]


def whole_number(minimum: int) -> Callable[[str], int]:
    """An argparse type: an integer >= ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = minimum - 1
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be a whole number >= {minimum}, got {text!r}")
        return value

    return parse


_NUMBER_LISTS = ("--start", "--goal")
"""Options whose value is a list of numbers that may begin with a minus sign."""


def attach_negative_values(argv: Sequence[str]) -> list[str]:
    """``--start -0.1,0.2`` as ``--start=-0.1,0.2``: argparse takes a value that begins with
    ``-`` and is no plain number for an option and refuses it."""
    out: list[str] = []
    args = list(argv)
    i = 0
    while i < len(args):
        token = args[i]
        nxt = args[i + 1] if i + 1 < len(args) else ""
        if token in _NUMBER_LISTS and _negative_number_first(nxt):
            out.append(f"{token}={nxt}")
            i += 2
            continue
        out.append(token)
        i += 1
    return out


def _negative_number_first(value: str) -> bool:
    """Whether ``value`` starts with a negative number: ``-0.1,...``, ``-.5,...``, or ``-inf,...``
    and ``-nan,...``, which the list's own parser then refuses with its message."""
    head = value.split(",", 1)[0].lower()
    if len(head) < 2 or head[0] != "-":
        return False
    return head[1] in "0123456789." or head[1:] in ("inf", "infinity", "nan")
