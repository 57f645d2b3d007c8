"""Robots from names and files: a bundled arm, a screw description (JSON/TOML) or a model file.

A screw-description file holds one table whose keys are the keywords of
:meth:`~sclerp_qp.robot.robot.Robot.from_screws` (``home`` a 4x4 list). Its values are checked
for their JSON type here, before the robot is built, so that a file's mistake is reported as an
:class:`~sclerp_qp.errors.InvalidRobotError` naming the file and the key.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ..errors import InvalidInputError, InvalidRobotError, UnknownChoiceError

SCREW_FILES = (".json", ".toml")
"""Suffixes of screw-description files."""
MODEL_FILES = (".xml", ".mjcf", ".urdf")
"""Suffixes of model files (MJCF or URDF), loaded with :meth:`Robot.from_mjcf`."""
SCREW_KEYS = (
    "axes",
    "points",
    "home",
    "lower",
    "upper",
    "joint_types",
    "names",
    "velocity_limits",
    "acceleration_limits",
    "link_radius",
    "model_name",
)
"""The keys of a screw-description file: the keywords of :meth:`Robot.from_screws`."""
SCREW_REQUIRED = ("axes", "points", "home", "lower", "upper")
"""The keys a screw-description file must have."""

MAX_LIMIT = 1e6
"""The largest joint limit magnitude (rad or m) a file may give: larger ones mean "unlimited"
and would overflow the random sampling of the multi-start IK."""

_VECTORS = ("lower", "upper", "velocity_limits", "acceleration_limits")
_MATRICES = ("axes", "home")
_STRINGS = ("joint_types", "names")


def load_robot(spec: str | Path, ee_site: str | None = None):
    """A robot from a bundled name, a screw-description file, or an MJCF/URDF model file.

    Args:
        spec: A bundled name (:data:`sclerp_qp.robot.bundled.BUNDLED`), a ``.json`` or ``.toml``
            file whose keys are the keywords of :meth:`Robot.from_screws` (``home`` a 4x4 list),
            or an ``.xml``/``.mjcf``/``.urdf`` file.
        ee_site: The end-effector site (or body) of a model file (required there); a bundled arm
            and a screw description use their own site ``"ee"`` (any other name is refused).

    Raises:
        UnknownChoiceError: An unknown key in a screw file (lists the valid keys).
        InvalidRobotError: An unknown name that is no file either (lists the bundled names), a
            missing or unreadable file, a key of the wrong type, missing keys, a bad model.
        InvalidInputError: ``ee_site`` missing for a model file, or another than ``"ee"`` for a
            bundled arm or a screw description.
    """
    from . import bundled as robots
    from .robot import Robot

    spec = str(spec)
    path = Path(spec)
    if spec in robots.BUNDLED:
        if ee_site not in (None, "ee"):
            raise InvalidInputError(
                f"ee_site applies to a model file; the bundled {spec!r} uses 'ee'"
            )
        return robots.get(spec)
    suffix = path.suffix.lower()
    formats = ", ".join(SCREW_FILES + MODEL_FILES)
    if not suffix:
        err = UnknownChoiceError("robot", spec, robots.BUNDLED)
        raise InvalidRobotError(f"{err}; or give a robot file ({formats})")
    if suffix not in SCREW_FILES + MODEL_FILES:
        raise InvalidRobotError(f"robot file {spec!r}: unknown format {suffix!r}; valid: {formats}")
    if path.is_dir():
        raise InvalidRobotError(f"robot file {spec!r} is a directory, not a file")
    if not path.is_file():
        raise InvalidRobotError(f"robot file {spec!r} does not exist")
    if suffix in MODEL_FILES:
        if not ee_site:
            raise InvalidInputError(f"ee_site is required with the model file {spec!r}")
        try:
            return Robot.from_mjcf(path, ee_site)
        except InvalidRobotError as exc:  # MuJoCo's compile errors span several lines
            raise InvalidRobotError(_one_line(exc)) from exc
        except InvalidInputError:
            raise
        except (TypeError, ValueError, OverflowError) as exc:
            raise InvalidRobotError(f"robot file {path.name}: {_one_line(exc)}") from exc
    if ee_site not in (None, "ee"):
        raise InvalidInputError(
            f"ee_site applies to a model file; the screw description {path.name} ends at its "
            f"home pose, site 'ee', not {ee_site!r}"
        )
    keys = read_screw_file(path)
    unknown = sorted(set(keys) - set(SCREW_KEYS))
    if unknown:
        raise UnknownChoiceError(f"key in {path.name}", unknown[0], SCREW_KEYS)
    missing = [k for k in SCREW_REQUIRED if k not in keys]
    if missing:
        raise InvalidRobotError(f"{path.name} lacks the key(s) {', '.join(missing)}")
    check_screw_keys(keys, path.name)
    try:
        return Robot.from_screws(**keys)
    except InvalidInputError as exc:
        raise InvalidRobotError(f"{path.name}: {_one_line(exc)}") from exc
    except (TypeError, ValueError, OverflowError) as exc:
        raise InvalidRobotError(f"{path.name}: {_one_line(exc)}") from exc


def read_screw_file(path: str | Path) -> dict[str, Any]:
    """The table of a ``.json`` or ``.toml`` screw-description file (keys not yet checked).

    Raises:
        InvalidRobotError: The file is not UTF-8, not valid JSON/TOML, or not a table.
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InvalidRobotError(
            f"{path.name} is not UTF-8 text (byte {exc.start}: {exc.object[exc.start]:#04x})"
        ) from None
    try:
        if path.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            try:
                import tomllib
            except ModuleNotFoundError:  # Python 3.10
                raise InvalidRobotError(
                    f"{path.name}: TOML needs Python 3.11 or newer; use a .json file"
                ) from None
            data = tomllib.loads(text)
    except ValueError as exc:  # json.JSONDecodeError and tomllib.TOMLDecodeError
        raise InvalidRobotError(
            f"{path.name} is not valid {path.suffix[1:]}: {_one_line(exc)}"
        ) from None
    except RecursionError:
        raise InvalidRobotError(
            f"{path.name} nests lists or tables too deeply to read (a screw description is at "
            "most three levels deep)"
        ) from None
    if not isinstance(data, dict):
        raise InvalidRobotError(f"{path.name} must hold a table (object) of from_screws keywords")
    return data


def check_screw_keys(keys: dict[str, Any], source: str = "the screw description") -> None:
    """Check the JSON types of a screw description's values before :meth:`Robot.from_screws`.

    Numbers must be finite floats (an integer too large for a float is refused), ``lower`` and
    ``upper`` within :data:`MAX_LIMIT`, ``link_radius`` a number, ``model_name`` a string,
    ``joint_types`` and ``names`` lists of strings.

    Raises:
        InvalidRobotError: Naming ``source``, the key and what it must be.
    """
    for key, value in keys.items():
        if key in _VECTORS:
            if value is None and key not in SCREW_REQUIRED:
                continue
            numbers = _numbers(value, 1, f"{source}: {key}", "a list of numbers")
            if key in ("lower", "upper") and any(abs(v) > MAX_LIMIT for v in numbers):
                raise InvalidRobotError(
                    f"{source}: {key} must be finite joint limits of magnitude at most "
                    f"{MAX_LIMIT:g} (rad or m), got {value!r}"
                )
        elif key in _MATRICES:
            what = "a 4x4 list of lists of numbers" if key == "home" else "a list of 3-vectors"
            _numbers(value, 2, f"{source}: {key}", what)
        elif key == "points":
            if not isinstance(value, list):
                raise InvalidRobotError(f"{source}: points must be a list of 3-vectors or null")
            for i, p in enumerate(value):
                if p is not None:
                    _numbers(p, 1, f"{source}: points[{i}]", "a 3-vector or null")
        elif key == "link_radius":
            _number(value, f"{source}: link_radius", "a number (m)")
        elif key == "model_name":
            if not isinstance(value, str) or not value:
                raise InvalidRobotError(
                    f"{source}: model_name must be a non-empty string, got {value!r}"
                )
        elif key in _STRINGS and value is not None:
            if not isinstance(value, list) or not all(isinstance(s, str) for s in value):
                raise InvalidRobotError(f"{source}: {key} must be a list of strings, got {value!r}")


def _number(value: Any, where: str, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidRobotError(f"{where} must be {what}, got {_short(value)}")
    try:
        x = float(value)
    except OverflowError:
        raise InvalidRobotError(
            f"{where} must be {what}: an integer too large for a float"
        ) from None
    if not math.isfinite(x):
        raise InvalidRobotError(f"{where} must be {what}, finite, got {value!r}")
    return x


def _numbers(value: Any, depth: int, where: str, what: str) -> list[float]:
    """The flattened numbers of a nested list ``depth`` levels deep."""
    if not isinstance(value, list):
        raise InvalidRobotError(f"{where} must be {what}, got {_short(value)}")
    if depth == 1:
        return [_number(v, where, what) for v in value]
    return [x for v in value for x in _numbers(v, depth - 1, where, what)]


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _one_line(exc: BaseException) -> str:
    """The exception's message on one line (MuJoCo's compile errors span several)."""
    return "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())
