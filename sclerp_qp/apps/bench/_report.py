"""Writing a benchmark's report: its markdown and, beside it, its JSON record."""

from __future__ import annotations

import os
import platform
import subprocess
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

from ..atomic import atomic_path


def bench_command(name: str, cases: int, quick: bool) -> str:
    """The command line that reproduces a run: ``sclerp-qp bench NAME --quick | --cases N``."""
    return f"sclerp-qp bench {name}" + (" --quick" if quick else f" --cases {cases}")


def report_heading(title: str, command: str, seconds: float) -> str:
    """A report's first lines: its title, then the command, today's date and the run's minutes."""
    today = datetime.now(timezone.utc)
    return f"# {title}\n\n`{command}` — {today:%Y-%m-%d}, {seconds / 60:.1f} min"


def run_record(command: str, **fields: object) -> dict:
    """A JSON record's head (the command, the time now, UTC) followed by ``fields``."""
    date = datetime.now(timezone.utc).isoformat(timespec="seconds")
    return {"command": command, "date": date, **fields}


def write_report(out_dir: str | Path, stem: str, markdown: str, json_text: str | None) -> Path:
    """Write ``<stem>.md`` and then ``<stem>.json`` (if given) in ``out_dir``, each atomically.

    The folder is created if needed. An interrupted run leaves each file whole, old or new; the
    JSON record is written last, so a new one always comes with its new markdown.

    Returns:
        The markdown file's path.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [(out / f"{stem}.md", markdown)]
    if json_text is not None:
        written.append((out / f"{stem}.json", json_text))
    for path, text in written:
        with atomic_path(path) as temp:
            temp.write_text(text, encoding="utf-8")
    return out / f"{stem}.md"


def git_version() -> str:
    """``git describe --always --dirty`` of the working tree, or ``"unknown"``."""
    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty"],
            cwd=Path(__file__).parent,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip()


def machine() -> dict:
    """The CPU, Python, platform and versions of the packages a run depends on."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = {}
    for package in ("numpy", "mujoco", "mink", "qpsolvers", "daqp", "osqp"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = "not installed"
    return {
        "cpu": f"{cpu} ({os.cpu_count()} cores)",
        "python": platform.python_version(),
        "platform": platform.platform(),
        "versions": versions,
    }
