"""What a Robot's model was parsed from (its text and file), so that a copy is parsed alike."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import mujoco

from ..errors import InvalidRobotError
from .urdf import add_urdf_velocity_limits


class ModelSource(NamedTuple):
    """The model text a Robot was parsed from: what a pickled Robot is rebuilt from.

    Attributes:
        text: The MJCF (or URDF) text, verbatim.
        path: The file it was read from, or None. Where that file still holds ``text`` it is
            parsed from there, so that includes and meshes beside it resolve.
    """

    text: str
    path: str | None = None

    def parse(self) -> mujoco.MjSpec:
        """A fresh spec parsed from the source.

        Raises:
            InvalidRobotError: If MuJoCo cannot parse it (e.g. the file is not on this machine
                and the text includes other files).
        """
        if self.path is not None and read_text(self.path) == self.text:
            try:
                spec = mujoco.MjSpec.from_file(self.path)
            except ValueError as exc:
                raise InvalidRobotError(f"MuJoCo cannot parse {self.path!r}: {exc}") from exc
        else:
            try:
                spec = mujoco.MjSpec.from_string(self.text)
            except ValueError as exc:
                moved = "" if self.path is None else f" ({self.path!r} is not here as it was)"
                raise InvalidRobotError(
                    f"MuJoCo cannot parse the pickled model text{moved}: {exc}"
                ) from exc
        add_urdf_velocity_limits(spec, self.text, "the pickled model text")
        return spec


def read_text(path: str) -> str | None:
    """The text of the file at ``path``, or None if it cannot be read as text."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None
