"""Atomic file writes: a temporary name in the same folder, then ``os.replace``.

An interrupted run then leaves either the old file or the new one, never half of one. The
temporary name keeps the file's suffix (``.path.png.tmp-<random>.png``) so that writers which pick
a format from it (matplotlib, Pillow) still do.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

TEMP_MARK = ".tmp-"
"""Part of every temporary name: a leftover one is recognised as this package's."""


def _file_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


_MODE = _file_mode()


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success move it onto ``path``.

    The folder is created if needed. On an exception the temporary file is removed and ``path``
    is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(
        prefix=f".{path.name}{TEMP_MARK}", suffix=path.suffix, dir=path.parent
    )
    os.close(fd)
    temp = Path(name)
    try:
        yield temp
        os.chmod(temp, _MODE)  # mkstemp makes it private; give it an ordinary file's mode
        os.replace(temp, path)
    except BaseException:
        temp.unlink(missing_ok=True)
        raise


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as temp:
        temp.write_text(text)
    return Path(path)
