"""A command's output folder: which folders may be written into, what an earlier run left.

An existing folder is never wiped. It is written into when it is empty, holds an earlier output
of this package (a ``summary.json`` whose ``generator`` is ``"sclerp-qp"``) or what an interrupted
run left (no ``summary.json``, only names these outputs use); any other non-empty folder is refused
unless ``force=True``, and even then only the files named above are replaced. Every file is
written atomically (:mod:`.atomic`) and ``summary.json`` last, listing the files of this run: the
files an earlier summary listed go with it before the first file is written (an interrupted run
leaves no mix of two runs), and files an interrupted run left that this run did not rewrite are
listed as ``stale``.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any, NamedTuple

from ..errors import InvalidInputError
from .atomic import TEMP_MARK

GENERATOR = "sclerp-qp"
"""The ``generator`` entry of every ``summary.json`` this package writes."""


class OutputFolderError(InvalidInputError):
    """The output folder cannot be written, or holds files this package did not write."""


def prepare_out_dir(out_dir: str | Path, force: bool = False) -> Path:
    """Create ``out_dir`` if needed and check that it may be written into.

    Args:
        out_dir: The output folder.
        force: Write into a non-empty folder that holds no earlier output of this package.

    Returns:
        The folder as a :class:`~pathlib.Path`.

    Raises:
        OutputFolderError: If the path is a file, cannot be created or written, or is a non-empty
            folder with foreign files and ``force`` is False.
    """
    path = Path(out_dir)
    if path.exists() and not path.is_dir():
        raise OutputFolderError(f"output folder {str(path)!r} is a file, not a folder")
    if (
        path.is_dir()
        and any(path.iterdir())
        and not force
        and not _is_our_output(path)
        and not _is_interrupted_output(path)
    ):
        raise OutputFolderError(
            f"output folder {str(path)!r} is not empty and holds no earlier sclerp-qp output; "
            "pass --force to write into it (files are replaced, no other file is deleted)"
        )
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".sclerp-qp-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise OutputFolderError(
            f"output folder {str(path)!r} cannot be written: {exc.strerror or exc}"
        ) from exc
    return path


def _is_our_output(path: Path) -> bool:
    return _read_summary(path) is not None


def _read_summary(path: Path) -> dict[str, Any] | None:
    try:
        summary = json.loads((path / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    return summary if isinstance(summary, dict) and summary.get("generator") == GENERATOR else None


_OUTPUT_NAME = re.compile(
    r"[A-Za-z0-9_-]+(_timed)?\.csv|path\.png|joints\.png|joints_timed\.png"
    r"|frame_\d+_[A-Za-z0-9_-]+\.png|motion\.gif"
)
_METHOD_FOLDERS = ("pinv", "qp")


def _our_name(name: str) -> bool:
    return TEMP_MARK in name or _OUTPUT_NAME.fullmatch(name) is not None


def _inside(relative: str) -> bool:
    """True for a relative path of our output names that stays inside the folder."""
    parts = Path(relative).parts
    if parts == ("comparison.png",):
        return True
    return len(parts) == 2 and parts[0] in _METHOD_FOLDERS and _our_name(parts[1])


def _is_interrupted_output(path: Path) -> bool:
    """A folder left by an interrupted run: no summary.json, only names our outputs use."""
    for entry in path.iterdir():
        if entry.name in _METHOD_FOLDERS and entry.is_dir():
            if not all(f.is_file() and _our_name(f.name) for f in entry.iterdir()):
                return False
        elif not (entry.is_file() and (entry.name == "comparison.png" or TEMP_MARK in entry.name)):
            return False
    return True


class Previous(NamedTuple):
    """What an output folder held before this run wrote into it.

    Attributes:
        listed: Files (relative, POSIX) the earlier run's ``summary.json`` listed as its own.
        unlisted: Files of our output names that no summary lists: left by an interrupted run,
            or beside a summary written before summaries listed their files.
    """

    listed: frozenset[str]
    unlisted: frozenset[str]


def read_previous(out_dir: Path) -> Previous:
    """Read what an earlier run left in ``out_dir`` and remove its ``summary.json`` and the
    files it listed.

    Call it before the first file of a run is written: until the new ``summary.json`` is
    written last, the folder then looks like an interrupted run of this one, never like a
    finished one whose summary describes files that have since changed, nor a mix of two runs.
    """
    for temp in out_dir.rglob(f".*{TEMP_MARK}*"):  # half-written files of an interrupted run
        temp.unlink(missing_ok=True)
    summary = _read_summary(out_dir)
    if summary is None:
        if not _is_interrupted_output(out_dir):  # empty, or foreign files written into (--force)
            return Previous(frozenset(), frozenset())
        files = [p for p in out_dir.rglob("*") if p.is_file() and TEMP_MARK not in p.name]
        return Previous(frozenset(), frozenset(p.relative_to(out_dir).as_posix() for p in files))
    listed = summary.get("files")
    unlisted: set[str] = set()
    if not isinstance(listed, list):  # written before summaries listed their files
        moves = summary.get("moves") if isinstance(summary.get("moves"), list) else []
        listed = [m.get(k) for m in moves if isinstance(m, dict) for k in ("csv", "timed_csv")]
        files = (p.relative_to(out_dir).as_posix() for p in out_dir.rglob("*") if p.is_file())
        unlisted = {f for f in files if _inside(f)} - set(listed)
    listed = {f for f in listed if isinstance(f, str) and _inside(f)}
    (out_dir / "summary.json").unlink()
    # The earlier run's own files go with its summary: an interrupted run then leaves only its
    # new files (no goal2.csv of this run beside an old goal2_timed.csv).
    for name in sorted(listed):
        (out_dir / name).unlink(missing_ok=True)
    return Previous(frozenset(listed), frozenset(unlisted))


def remove_stale(out_dir: Path, previous: Previous, written: set[str]) -> list[str]:
    """Remove the files the earlier summary listed that this run did not rewrite (they were
    this package's and are no longer current); return those an interrupted run left, which are
    kept and listed as ``stale`` (relative, sorted)."""
    for name in sorted(previous.listed - written):
        (out_dir / name).unlink(missing_ok=True)
    return sorted(n for n in previous.unlisted - written if (out_dir / n).is_file())
